"""What the commands share: the options every command takes, the argument types, the input checks
(all before any solve) and the one error type of bad input (:class:`UsageError`).

Imports are made where a check needs them: building the parser imports no Pyomo.
"""
from __future__ import annotations

import argparse
import errno
import contextlib
import os
import secrets
import sys
from pathlib import Path

SCHEMES = ("trapezoidal", "radau", "legendre", "backward_euler")
BACKENDS = ("ipopt", "cyipopt", "casadi")   # emodel.solver.backends.BACKENDS (a test keeps them equal)
ESC_MODELS = ("current", "power")           # emodel.params.ESC.MODELS (a test keeps them equal)
FIGURE_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg")


class UsageError(Exception):
    """Bad input from the user: printed as one line, exit code 2."""


class OutputError(Exception):
    """An output that could not be written after the work, the report printed before it: one line, exit 1."""


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors: the message and where to look, not the usage block."""

    def error(self, message):
        raise UsageError(f"{message} (see `{self.prog} --help`)")


# -- argument types -------------------------------------------------------------------------
def positive_int(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def positive_float(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return value


def nfe(text):
    from emodel.mission import budget

    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number of intervals, got {text!r}") from None
    if not 2 <= value <= budget.MAX_INTERVALS:
        raise argparse.ArgumentTypeError(f"must be in [2, {budget.MAX_INTERVALS}] intervals per phase, got {value} "
                                         f"({budget.MAX_INTERVALS} is the budget of the whole problem, all phases "
                                         f"together: {budget.cost(budget.MAX_INTERVALS)})")
    return value


def fraction(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not 0 < value < 1:
        raise argparse.ArgumentTypeError(f"must be a number in (0, 1), e.g. 1e-3, got {text!r}")
    return value


def cell_name(text):
    if not text.strip():
        raise argparse.ArgumentTypeError("give a catalogue cell name (see emodel/data/cells.toml), got an empty "
                                         "string")
    return text


def cell_names(text):
    if not text.strip():
        raise argparse.ArgumentTypeError("give 'all' or a comma list of catalogue cells, got an empty string")
    return text


# -- the options ------------------------------------------------------------------------------
def add_common(p, *, mission=True):
    """The options of every command that builds a problem.  ``mission=False``: a command that names its
    missions otherwise (pareto, campaign); ``--mission`` is still read, unlisted, so that the command can
    say what to give instead (and so that argparse does not take it for an abbreviation of ``--missions``)."""
    if mission:
        p.add_argument("--mission", default="max_range",
                       help="a ready mission (max_range, min_capacity, climb, climb_cruise_descent, loiter, "
                            "hot_climb) or a path to a mission .py file")
    else:
        p.add_argument("--mission", default=None, help=argparse.SUPPRESS)
    p.add_argument("--aircraft", default="bwb6", help="bundled test bed name or path to a TOML parameter file "
                                                       "(default bwb6)")
    p.add_argument("--cell", type=cell_name, default=None, help="replace the aircraft's cell by a catalogue cell "
                                                 "(e.g. INR21700-P42A; see emodel/data/cells.toml)")
    p.add_argument("--no-rate-limits", action="store_true",
                   help="drop the aircraft file's [rate_limits]: the paper's formulation, in which the controls "
                        "may jump between nodes (default: the aircraft's limits in every phase)")
    p.add_argument("--thermal", action="store_true",
                   help="model the cells' temperature with its limit (docs/MODEL.md s.12; the aircraft file's "
                        "[thermal] table); default: none, as the paper")
    p.add_argument("--nfe", type=nfe, default=None, help="intervals (elements) per phase (default: the mission's)")
    p.add_argument("--scheme", choices=SCHEMES, default=None,
                   help="transcription of every phase (default: the mission's, trapezoidal)")
    p.add_argument("--ncp", type=positive_int, default=None,
                   help="collocation points per element for radau / legendre (default 3)")

    p.add_argument("--backend", choices=BACKENDS, default=None,
                   help="IPOPT front end: ipopt (default: emodel's callbacks on CasADi's Ipopt), cyipopt, "
                        "casadi (nlpsol)")
    p.add_argument("--ipopt", action="append", default=[], metavar="NAME=VALUE", type=ipopt_option,
                   help="an IPOPT option for every solve, laid over the mission's (e.g. --ipopt max_iter=300 "
                        "--ipopt linear_solver=mumps); repeatable")
    p.add_argument("--esc-model", choices=ESC_MODELS, default=None,
                   help="ESC model (default: the aircraft file's)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a report")


def add_mesh(p):
    """``--mesh`` and ``--mesh-tol``: how the answer's mesh is chosen (emodel.mission.refinement)."""
    p.add_argument("--mesh", choices=("auto", "fixed"), default=None,
                   help="auto (default): refine the answer's mesh until its error estimate is under --mesh-tol "
                        "in every element and its objective settled, --nfe being the starting mesh; fixed: "
                        "the starting mesh only")
    p.add_argument("--mesh-tol", type=fraction, default=None, metavar="TOL",
                   help="local error of an element, as a share of a state's range, under which refinement stops "
                        "(default 1e-3)")


def add_cell_choice(p):
    """``--cells`` and the pack limits (design, pareto, campaign)."""
    p.add_argument("--cells", type=cell_names, default=None, metavar="all|NAME,NAME",
                   help="choose the cell as well: 'all' catalogue cells or a comma list (emodel/data/cells.toml)")
    p.add_argument("--max-pack-mass", type=positive_float, default=None, metavar="KG",
                   help="pack limit: mass of the cells, NS NP m_C (replaces the box's NP_max; sets NS NP <= N)")
    p.add_argument("--max-pack-voltage", type=positive_float, default=None, metavar="V",
                   help="pack limit: voltage at full charge, NS U_full (replaces the box's NS_max)")
    p.add_argument("--max-cells", type=positive_int, default=None, metavar="N",
                   help="pack limit: number of cells NS NP (replaces the box's NP_max; sets NS NP <= N)")


def add_scheduler(p):
    """``--scheduler``: the point solves on the workers of a running Dask scheduler."""
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="a running Dask scheduler (tcp://host:8786): the point solves go to its workers, with the "
                        "same answer as --jobs 1 (pip install 'emodel[dask]'; see the docs, 'From a laptop to a "
                        "cluster')")


@contextlib.contextmanager
def cluster(args):
    """The :class:`~emodel.parallel.cluster.Cluster` of ``--scheduler`` (None without it), closed afterwards."""
    if not getattr(args, "scheduler", None):
        yield None
        return
    if getattr(args, "jobs", None) not in (None, 1):
        raise UsageError("give --jobs N (processes on this machine) or --scheduler ADDRESS (a cluster), not both")
    from emodel.studies.cluster import ClusterError, connect

    try:
        workers = connect(args.scheduler)
    except ClusterError as exc:
        raise UsageError(f"--scheduler {args.scheduler}: {exc}") from None
    with workers:
        yield workers


# -- input checks, all before any solve ------------------------------------------------
def output_path(path, what, suffixes=None):
    """Refuse an output path that cannot be written, before the work that fills it.  Checked by trying,
    as the write will: an existing file is opened for writing (and left as it is); for a new one, a
    scratch file with a name as long as its own is created in its folder and removed.  So a folder
    that takes no new file (/proc, even for root, whom os.access lets through), a name longer than
    the folder takes or a path longer than PATH_MAX are refused now, not after the work."""
    if path is None:
        return None
    if not str(path).strip():
        raise UsageError(f"{what}: give a file name, got an empty string")
    target = Path(path)
    if suffixes and target.suffix.lower() not in suffixes:
        raise UsageError(f"{what} {path}: give a file ending in {', '.join(suffixes)}")
    try:
        existing = os.stat(target)   # through a link: what the write will open
    except FileNotFoundError:
        existing = None
    except OSError as exc:   # too long a name or path, a file where a folder should be, ...
        raise UsageError(f"{what} {path}: cannot create a file there ({exc.strerror or exc})") from None
    if existing is not None and target.is_dir():
        raise UsageError(f"{what} {path}: is a folder; give a file name")
    if existing is None and not target.parent.is_dir():
        raise UsageError(f"{what} {path}: the folder {target.parent} does not exist")
    try:
        _try_writing(target, existing is not None)
    except OSError as exc:
        problem = "cannot write it" if existing is not None else "cannot create a file there"
        raise UsageError(f"{what} {path}: {problem} ({exc.strerror or exc})") from None
    return path


def _try_writing(target, exists):
    if exists:   # opened for writing, not truncated; a FIFO with no reader yet (ENXIO) will have one
        try:
            os.close(os.open(target, os.O_WRONLY | os.O_NONBLOCK | os.O_CLOEXEC))
        except OSError as exc:
            if exc.errno != errno.ENXIO:
                raise
        return
    length = max(len(os.fsencode(target.name)), 12)   # 12: enough random characters not to collide
    while True:
        scratch = target.with_name(("." + secrets.token_hex(length // 2 + 1))[:length])
        try:
            descriptor = os.open(scratch, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC, 0o600)
        except FileExistsError:
            continue
        os.close(descriptor)
        os.unlink(scratch)
        return


def emit(text):
    """Print a command's report (or its JSON) and flush it: standard output that cannot take it (a full
    device) is an OutputError; a reader gone away (BrokenPipeError) ends the command quietly."""
    try:
        print(text)
        sys.stdout.flush()
    except BrokenPipeError:
        raise
    except OSError as exc:
        raise OutputError(f"could not write the report to standard output ({exc.strerror or exc})") from None


def write_output(what, path, write):
    """``write()`` the file option ``what`` names (``--plot``, ``--csv``), after the report is printed:
    an OS error (a full disk) is one OutputError line naming the path."""
    try:
        write()
    except OSError as exc:
        raise OutputError(f"{what} {path}: could not write it ({exc.strerror or exc})") from None


def aircraft(args):
    """The aircraft of ``--aircraft``, with the cell of ``--cell`` and the ESC model of ``--esc-model`` if
    given (and ``--thermal``): every setting of the aircraft travels inside it."""
    from emodel.params import ParameterError, load_aircraft

    try:
        ac = load_aircraft(args.aircraft)
    except ParameterError as exc:   # the message names the file and the key
        raise UsageError(str(exc)) from None
    if getattr(args, "cell", None):
        try:
            ac = ac.with_cell(args.cell)
        except ParameterError as exc:
            raise UsageError(f"--cell {args.cell}: {exc}") from None
    if getattr(args, "no_rate_limits", False):
        ac = ac.without_rate_limits()
    ac = ac.with_esc_model(getattr(args, "esc_model", None))   # argparse has checked the name
    if getattr(args, "thermal", False):
        try:
            ac = ac.with_thermal()
        except ParameterError as exc:
            raise UsageError(f"--thermal: {exc}") from None
    return ac


def check_topology(ac, NS, NP):
    d = ac.design
    for label, value, lo, hi in (("NS", NS, d.NS_min, d.NS_max), ("NP", NP, d.NP_min, d.NP_max)):
        if value is not None and not (lo <= value <= hi):
            raise UsageError(f"{label} = {value:g} is outside the design box [{lo}, {hi}] of aircraft {ac.name!r} "
                             f"(a pack needs at least {d.NS_min} cells in series and {d.NP_min} in parallel)")


def ipopt_option(text):
    """NAME=VALUE of ``--ipopt``: (name, the value's word), read by the option's type later."""
    name, sep, value = text.partition("=")
    if not sep or not name.strip() or not value.strip():
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE (e.g. max_iter=300), got {text!r}")
    return name.strip(), value.strip()


def solver_settings(args):
    """The solver settings of ``--backend`` and ``--ipopt`` (emodel.solver.SolverSettings), each value read
    by its option's type and checked by IPOPT itself before anything is solved
    (emodel.solver.backends.read_options)."""
    from emodel.solver.backends import check_options, read_options
    from emodel.solver.ipopt_options import OptionError
    from emodel.solver.settings import SolverSettings

    words = dict(getattr(args, "ipopt", None) or [])
    try:
        options = read_options(words) if words else {}
        if options:
            check_options(options)   # and the lines of an option file one names
        return SolverSettings(args.backend, options)
    except (ValueError, OptionError) as exc:
        raise UsageError(f"--ipopt: {exc}") from None


def transcription(args):
    """``nfe``, ``scheme``, ``ncp``, ``mesh``, ``mesh_tol`` as the command line gives them (None: the
    mission's own)."""
    if args.ncp is not None and args.scheme not in ("radau", "legendre"):
        raise UsageError("--ncp is for --scheme radau or legendre")
    out = {"nfe": args.nfe, "scheme": args.scheme, "ncp": args.ncp}
    if hasattr(args, "mesh"):   # the commands with --mesh (add_mesh)
        if args.mesh_tol is not None and args.mesh == "fixed":
            raise UsageError("--mesh-tol is the tolerance of --mesh auto; with --mesh fixed nothing is refined")
        out.update(mesh=args.mesh, mesh_tol=args.mesh_tol)
    return out


def pack_limits(args):
    """The pack limits of ``--max-pack-mass``, ``--max-pack-voltage``, ``--max-cells``."""
    from emodel.studies.pack_limits import PackLimits

    try:
        return PackLimits(max_mass=args.max_pack_mass, max_voltage=args.max_pack_voltage, max_cells=args.max_cells)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def cell_list(args, ac):
    """The catalogue cells of ``--cells``, or the aircraft's own cell."""
    from emodel.params import ParameterError
    from emodel.studies.cells import catalogue_names

    if not args.cells:
        return [ac.cell]
    if args.cell:
        raise UsageError("give --cell NAME (one cell) or --cells LIST (choose among cells), not both")
    try:
        return catalogue_names(args.cells)
    except (ParameterError, ValueError) as exc:
        raise UsageError(f"--cells {args.cells}: {exc}") from None


def check_limits(limits, ac, cells):
    """Refuse pack limits that leave no design: for the one cell asked for, or for every cell."""
    refused = []
    for cell in cells:
        try:
            limits.box(ac.with_cell(cell))
        except ValueError as exc:
            refused.append(str(exc))
    if len(refused) == len(cells):   # the first cell's reason (too small or too large a pack) stands for all
        raise UsageError(refused[0] + (f" (the {len(cells) - 1} other cells likewise)" if len(cells) > 1 else ""))


def intervals_text(args) -> str:
    """The starting mesh as the command line gave it, for a report."""
    return f"--nfe {args.nfe} per phase" if getattr(args, "nfe", None) else "the mission's intervals per phase"


def study_notes(out, args, ac, *, compared="the designs", refined=False):
    """What a study over designs (design --cells, pareto, campaign) solved: the formulation, into its JSON
    and its report, and the mesh it compared them on (the starting mesh: one mesh for every design;
    ``refined``: the study's report says itself how its choice was refined)."""
    per_phase = intervals_text(args)
    out["json"]["formulation"] = ac.formulation
    notes = [f"formulation: {ac.formulation}"]
    if not refined:
        why = " (--mesh fixed; with --mesh auto the study's choice is refined)" if getattr(args, "mesh", None) == "fixed" \
            else ""
        notes.append(f"mesh: {compared} compared on the starting mesh ({per_phase}), not refined{why}")
    lines = out["report"].split("\n")
    out["report"] = "\n".join(lines[:1] + notes + lines[1:])   # under the report's first line, as design's
    return out

