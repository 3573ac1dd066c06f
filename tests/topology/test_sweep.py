"""Sweeps: warm-start chains, screening, failures, the result file, resuming, executors."""

import functools
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from emodel.topology import grid_points, sweep

from . import problems
from .problems import chained_point, counted_point, failing_point, interrupting_point, screen_small_pack

GRID = {"NS": range(2, 5), "NP": range(1, 5)}  # 12 points, chains along NP
TESTS_DIR = Path(__file__).resolve().parents[1]
REPO = TESTS_DIR.parent


def _comparable(table):
    return table.drop(columns="seconds").reset_index(drop=True)


def test_points_are_chained_along_the_last_key_and_screened_points_skipped():
    table = sweep(chained_point, GRID, screen=screen_small_pack, progress=False)
    assert list(zip(table["NS"], table["NP"])) == [tuple(p.values()) for p in grid_points(GRID)]
    row = table.set_index(["NS", "NP"])
    # NS * NP < 4 at (2, 1) and (3, 1): screened, never solved (no warm_from entry).
    assert row.loc[(2, 1), "status"] == row.loc[(3, 1), "status"] == "screened: NS*NP < 4"
    assert row.loc[[(2, 1), (3, 1)], "warm_from"].isna().all()
    # Each solved point starts from the previous solved point of its NS chain.
    assert row.loc[(2, 2), "warm_from"] == "none"
    assert row.loc[(2, 3), "warm_from"] == "2,2"
    assert row.loc[(4, 1), "warm_from"] == "none"
    assert row.loc[(4, 4), "warm_from"] == "4,3"
    # chained_point's objective is 10 NS + NP.
    assert row.loc[(4, 4), "objective"] == 44.0


def test_without_warm_start_every_point_starts_cold():
    table = sweep(chained_point, GRID, warm_start=False, progress=False)
    assert (table["warm_from"] == "none").all()


def test_a_raising_point_becomes_a_failed_row_and_the_chain_goes_on():
    table = sweep(failing_point, GRID, progress=False).set_index(["NS", "NP"])
    assert table.loc[(3, 2), "status"] == "failed"
    assert "synthetic solver crash" in table.loc[(3, 2), "message"]
    # The next point of the chain starts from the last point that returned warm data.
    assert table.loc[(3, 3), "warm_from"] == "3,1"
    assert (table.drop(index=(3, 2))["status"] != "failed").all()


def test_rows_go_to_the_csv_with_one_header(tmp_path):
    out = tmp_path / "surface.csv"
    # The first row written is screened and has fewer columns than the solved ones.
    table = sweep(chained_point, GRID, out=out, screen=screen_small_pack, progress=False)
    lines = out.read_text().splitlines()
    assert len(lines) == 1 + 12 and lines[0].startswith("NS,NP,status,objective")
    on_disk = pd.read_csv(out).fillna({"message": ""}).sort_values(["NS", "NP"]).reset_index(drop=True)
    pd.testing.assert_frame_equal(_comparable(on_disk), _comparable(table), check_dtype=False)


def test_rerun_solves_only_points_missing_from_the_file(tmp_path):
    out, log = tmp_path / "surface.csv", tmp_path / "calls.txt"
    sweep(chained_point, {"NS": range(2, 4), "NP": range(1, 5)}, out=out, progress=False)
    table = sweep(functools.partial(counted_point, log=log), GRID, out=out, progress=False)
    assert log.read_text().split() == ["4,1", "4,2", "4,3", "4,4"]
    assert len(table) == 12 and (table["status"].notna()).all()
    assert len(pd.read_csv(out)) == 12


def test_ctrl_c_stops_the_sweep_and_keeps_the_finished_rows(tmp_path):
    out = tmp_path / "surface.csv"
    with pytest.raises(KeyboardInterrupt):
        sweep(interrupting_point, GRID, out=out, progress=False)
    # In this process chains run one after another: the NS = 2 chain was complete.
    written = pd.read_csv(out)
    assert list(zip(written["NS"], written["NP"])) == [(2, 1), (2, 2), (2, 3), (2, 4)]


@pytest.mark.parametrize("jobs", [1, 2])
def test_interrupted_sweep_resumes_without_recomputing(tmp_path, jobs):
    out, log = tmp_path / "surface.csv", tmp_path / "calls.txt"
    script = (
        "import functools, sys\n"
        "from emodel.topology import sweep\n"
        "from topology.problems import counted_point\n"
        f"sweep(functools.partial(counted_point, log={str(log)!r}, crash_at=7), "
        f"{{'NS': range(2, 5), 'NP': range(1, 5)}}, jobs={jobs}, out={str(out)!r}, progress=False)\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), str(TESTS_DIR)])}
    crashed = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True)
    assert crashed.returncode != 0
    if jobs > 1:
        assert "rerun with the same out=" in crashed.stderr
    written = pd.read_csv(out)
    assert 0 < len(written) < 12
    log.unlink()

    table = sweep(functools.partial(counted_point, log=log), GRID, out=out, jobs=jobs, progress=False)
    done_before = set(zip(written["NS"], written["NP"]))
    recomputed = {tuple(map(int, line.split(","))) for line in log.read_text().split()}
    assert recomputed == {tuple(p.values()) for p in grid_points(GRID)} - done_before
    assert len(log.read_text().split()) == len(recomputed)
    assert len(table) == 12 and table["status"].notna().all()
    final = pd.read_csv(out)
    assert len(final) == 12 and not final.duplicated(["NS", "NP"]).any()


def test_process_pool_gives_the_same_table_as_in_process():
    serial = sweep(chained_point, GRID, screen=screen_small_pack, progress=False)
    parallel = sweep(chained_point, GRID, screen=screen_small_pack, jobs=2, progress=False)
    pd.testing.assert_frame_equal(_comparable(parallel), _comparable(serial))


def test_dask_local_cluster_executor():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        table = sweep(chained_point, GRID, executor=client.get_executor(), screen=screen_small_pack, progress=False)
    serial = sweep(chained_point, GRID, screen=screen_small_pack, progress=False)
    pd.testing.assert_frame_equal(_comparable(table), _comparable(serial))


def test_a_file_from_another_sweep_is_refused(tmp_path):
    out = tmp_path / "other.csv"
    pd.DataFrame({"x": [1], "status": ["optimal"]}).to_csv(out, index=False)
    with pytest.raises(ValueError, match="no column NS, NP"):
        sweep(chained_point, GRID, out=out, progress=False)


def test_parquet_round_trip(tmp_path):
    pytest.importorskip("pyarrow")
    out = tmp_path / "surface.parquet"
    sweep(chained_point, {"NS": range(2, 4), "NP": range(1, 5)}, out=out, progress=False)
    table = sweep(functools.partial(counted_point, log=tmp_path / "calls.txt"), GRID, out=out, progress=False)
    assert len(table) == 12 and len(pd.read_parquet(out)) == 12


def test_problems_module_is_importable_by_name():
    # Process-pool workers unpickle the point functions by module name.
    assert chained_point.__module__ == problems.__name__
