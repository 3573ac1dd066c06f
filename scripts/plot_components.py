"""Component curves: cell discharge at 0.2 C, 1 C, 2 C (the paper's Fig. 2 analogue) and the
ducted fan's CT, CQ and efficiency against J with the table points (MODEL.md s.2 and s.5).

    python scripts/plot_components.py [--aircraft bwb6] [--out out/]
"""

import argparse
from pathlib import Path

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from emodel import load_aircraft  # noqa: E402


def plot_cell(ac, path):
    cell = ac.cell
    # 1 C on the model capacity Q_max, as the file counts it (bwb6: I_curve = 0.67 A is
    # "0.2 C" and I_max = 6.7 A is "2 C" of Q_max = 3.35 Ah)
    one_c = cell.Q_max
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    Q = np.linspace(0.0, 0.999 * cell.Q_max, 800)
    for c_rate in (0.2, 1.0, 2.0):
        I = c_rate * one_c
        U = cell.voltage(Q, I)
        keep = U >= 0.9 * cell.U_cutoff
        ax.plot(Q[keep], U[keep], label=f"{c_rate:g} C ({I:.2f} A)")
    ax.plot([0.0, cell.Q_exp, cell.Q_nom], [cell.U_full, cell.U_exp, cell.U_nom], "ko",
            label=f"datasheet points at I_curve = {cell.I_curve:g} A")
    ax.axhline(cell.U_cutoff, color="0.5", ls="--", lw=0.8, label="cut-off")
    ax.axvline(cell.Q_rated, color="0.5", ls=":", lw=0.8, label="rated capacity")
    U_C, K, A = cell.coefficients
    ax.set_title(f"{cell.name}: Tremblay-Dessaint model, U_C = {U_C:.4f} V, K = {K:.5f} V/Ah, "
                 f"A = {A:.4f} V", fontsize=8)
    ax.set_xlabel("consumed capacity Q_B (Ah)")
    ax.set_ylabel("terminal voltage U_B (V)")
    ax.set_ylim(0.9 * cell.U_cutoff, 1.02 * (U_C + A))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def plot_fan(ac, path):
    fan = ac.ducted_fan
    J = np.linspace(0.0, fan.J_max, 300)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9.0, 3.8))
    ax1.plot(J, fan.thrust_coefficient(J), "C0", label="CT cubic fit")
    ax1.plot(fan.J, fan.CT, "C0o", ms=4, label="CT table")
    ax1.plot(J, 5 * fan.torque_coefficient(J), "C1", label="5 CQ cubic fit")
    ax1.plot(fan.J, 5 * np.array(fan.CQ), "C1s", ms=4, label="5 CQ table")
    ax1.set_xlabel("advance ratio J = V/(n D)")
    ax1.set_ylabel("coefficient")
    ax1.grid(alpha=0.3)
    ax1.legend(fontsize=8)
    table_eta = np.array(fan.J) * np.array(fan.CT) / (2 * np.pi * np.array(fan.CQ))
    ax2.plot(J, fan.efficiency(J), "C2", label="eta_P = J CT/(2 pi CQ), fit")
    ax2.plot(fan.J, table_eta, "C2o", ms=4, label="from the table points")
    ax2.set_xlabel("advance ratio J")
    ax2.set_ylabel("fan efficiency eta_P")
    ax2.set_ylim(0.0, 1.0)
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8)
    fig.suptitle(f"ducted fan, D = {fan.diameter:g} m: CT, CQ fits (MODEL.md s.5)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--aircraft", default="bwb6", help="bundled name or TOML path")
    parser.add_argument("--out", default="out", type=Path, help="directory for the PNGs")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    ac = load_aircraft(args.aircraft)
    plot_cell(ac, args.out / "cell_discharge.png")
    plot_fan(ac, args.out / "fan_coefficients.png")
    print(f"wrote {args.out / 'cell_discharge.png'} and {args.out / 'fan_coefficients.png'}")


if __name__ == "__main__":
    main()
