"""Response-surface sweeps: one solve per grid point, in parallel, resumable.

``sweep(solve_point, {'NS': range(2, 17), 'NP': range(1, 17)})`` solves every
point of the cartesian product and returns one table row per point.

Warm starts run in chains: the grid is cut into lines along its last key
(for the grid above, one chain per NS, along NP), and each point of a chain
is started from the warm-start data the previous point of the same chain
returned.  Chains are independent, so they run in parallel; the parent
process drives them, submitting a chain's next point when its previous point
comes back.  Every finished point is written to ``out`` by the parent at
once, so an interrupted sweep loses at most the points that were running;
rerun with the same ``out`` and only the missing points are solved.

Pickling: with a process pool or a cluster executor, ``solve_point``,
``screen`` and everything they hold are pickled to the workers, and the
warm-start data travels back and forth between the parent and the workers.
Use module-level functions (or ``functools.partial`` of them with picklable
arguments); a lambda or a function defined inside another function fails
with a pickling error the first time a point is submitted.
"""

from __future__ import annotations

import importlib.util
import itertools
import math
import numbers
import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

import pandas as pd

from emodel.topology.progress import Progress, describe_point

FAILED = "failed"
OPTIMAL = "optimal"
SCREENED = "screened: "
LEADING_COLUMNS = ("status", "objective", "message")

SolvePoint = Callable[[dict, Any], Mapping[str, Any]]
Screen = Callable[[dict], "str | None"]


def grid_points(grid: Mapping[str, Iterable]) -> list[dict]:
    """The cartesian product of ``grid`` as a list of points, last key fastest."""
    keys = list(grid)
    axes = [list(values) for values in grid.values()]
    return [dict(zip(keys, combo)) for combo in itertools.product(*axes)]


def solve_one(solve_point: SolvePoint, point: dict, warm: Any, screen: Screen | None) -> tuple[dict, Any]:
    """Solve one point where it runs (a worker): the table row and the warm data out.

    An exception in ``solve_point`` becomes a row with status ``'failed'`` and
    the exception as message, so one bad point never stops a sweep.
    """
    row: dict[str, Any] = dict(point)
    start = time.perf_counter()
    warm_out = None
    try:
        reason = screen(dict(point)) if screen is not None else None
        if reason:
            row.update(status=SCREENED + str(reason), objective=math.nan, message=str(reason))
        else:
            result = dict(solve_point(dict(point), warm))
            warm_out = result.pop("warm", None)
            if "status" not in result:
                raise ValueError(f"solve_point returned {sorted(result)} without a 'status' entry")
            result.setdefault("objective", math.nan)
            result.setdefault("message", "")
            row.update({name: value for name, value in result.items() if name not in point})
    except Exception as exc:  # noqa: BLE001 - a failed point is a result, not a crash
        row.update(status=FAILED, objective=math.nan, message=f"{type(exc).__name__}: {exc}")
    row["seconds"] = time.perf_counter() - start
    return row, warm_out


class _InlineExecutor:
    """``submit`` runs the call at once in this process (``jobs=1``)."""

    def submit(self, fn, *args) -> Future:
        future: Future = Future()
        try:
            future.set_result(fn(*args))
        except Exception as exc:  # noqa: BLE001 - handed to the caller through the future
            future.set_exception(exc)
        return future


def _normalise(value: Any) -> Any:
    """A grid value as it compares after a round trip through a CSV file."""
    if isinstance(value, numbers.Number):
        return float(value)
    return str(value)


def _key(point: Mapping[str, Any], keys: Sequence[str]) -> tuple:
    return tuple(_normalise(point[name]) for name in keys)


class _ResultFile:
    """The rows of a sweep on disk: read once on start, one row added per point.

    CSV rows are appended and flushed one at a time.  When a row brings a
    column the file does not have yet (the first solved point after a
    screened one, say), the file is rewritten with the wider header through a
    temporary file and an atomic rename, so the header stays single and
    complete.  Parquet files cannot be appended to, so they are rewritten
    for every row the same way.
    """

    def __init__(self, path: str | os.PathLike, keys: Sequence[str]):
        self.path = Path(path)
        self.keys = list(keys)
        self.parquet = self.path.suffix.lower() in (".parquet", ".pq")
        if self.parquet and importlib.util.find_spec("pyarrow") is None:
            raise ImportError(f"writing the sweep to {self.path} needs pyarrow; install it or give out= a .csv path")
        self.columns: list[str] = []
        self.rows: list[dict] = []

    def load(self) -> dict[tuple, dict]:
        """The finished rows already in the file, by grid key."""
        if not self.path.exists() or self.path.stat().st_size == 0:
            return {}
        table = pd.read_parquet(self.path) if self.parquet else pd.read_csv(self.path)
        missing = [name for name in [*self.keys, "status"] if name not in table.columns]
        if missing:
            raise ValueError(
                f"{self.path} has no column {', '.join(missing)}, so it is not a sweep over "
                f"{', '.join(self.keys)}; give out= a new file or the file of this sweep"
            )
        self.columns = list(table.columns)
        self.rows = table.to_dict("records")
        finished = table.dropna(subset=[*self.keys, "status"])
        return {_key(row, self.keys): row for row in finished.to_dict("records")}

    def append(self, row: dict) -> None:
        self.rows.append(row)
        new_columns = [name for name in row if name not in self.columns]
        if new_columns or self.parquet or not self.path.exists():
            self.columns.extend(new_columns)
            self._rewrite()
            return
        with open(self.path, "a", newline="") as stream:
            pd.DataFrame([row], columns=self.columns).to_csv(stream, header=False, index=False)
            stream.flush()

    def _rewrite(self) -> None:
        table = pd.DataFrame(self.rows, columns=self.columns)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        scratch = self.path.with_name(self.path.name + ".tmp")
        if self.parquet:
            table.to_parquet(scratch, index=False)
        else:
            table.to_csv(scratch, index=False)
        os.replace(scratch, self.path)


def _order_columns(table: pd.DataFrame, keys: Sequence[str]) -> pd.DataFrame:
    first = [*keys, *(name for name in LEADING_COLUMNS if name in table.columns)]
    return table[first + [name for name in table.columns if name not in first]]


def _status_text(rows: Iterable[dict], sense: str | None, keys: Sequence[str]) -> str:
    rows = list(rows)
    solved = [row for row in rows if row.get("status") == OPTIMAL]
    if sense is None or not solved:
        return f"{len(solved)} optimal, {len(rows) - len(solved)} not"
    pick = min if sense == "min" else max
    best = pick(solved, key=lambda row: row["objective"])
    return f"best {best['objective']:.6g} at {describe_point({name: best[name] for name in keys})}"


def sweep(
    solve_point: SolvePoint,
    grid: Mapping[str, Sequence],
    *,
    jobs: int | None = None,
    executor: Any = None,
    out: str | os.PathLike | None = None,
    progress: bool = True,
    warm_start: bool = True,
    screen: Screen | None = None,
    sense: str | None = None,
) -> pd.DataFrame:
    """Solve ``solve_point`` at every point of ``grid``; one row per point.

    Parameters
    ----------
    solve_point:
        ``solve_point(point, warm) -> dict`` with at least ``'status'``
        (``'optimal'``, ``'infeasible'``, ...) and ``'objective'``, any other
        summary quantities as further entries, and ``'warm'``: picklable
        warm-start data for the next point of the chain, or ``None`` (then the
        next point gets the warm data of the last point that returned some).
        ``'warm'`` is not put in the table.  Module-level and picklable when
        the points run in other processes.
    grid:
        Name -> values, e.g. ``{'NS': range(2, 17), 'NP': range(1, 17)}``.
        Warm-start chains run along the last name.
    jobs:
        Local worker processes; ``None`` or 1 solves in this process.
    executor:
        Any ``concurrent.futures``-style executor (``submit(fn, *args)``
        returning a future), e.g. ``distributed.Client(...).get_executor()``;
        overrides ``jobs``.  The caller owns it and shuts it down.
    out:
        CSV file (or Parquet, if pyarrow is installed) that receives each row
        as its point finishes.  If it already holds rows of this grid, those
        points are not solved again and their rows are returned as read.
    progress:
        Draw a progress bar on stderr (only when stderr is a terminal).
    warm_start:
        ``False``: every point starts cold (``warm=None``) and runs as its
        own task.
    screen:
        ``screen(point) -> reason or None``, a cheap test that proves a point
        infeasible without a solve; a screened point gets status
        ``'screened: <reason>'`` and ``solve_point`` is not called for it.
    sense:
        ``'min'`` or ``'max'``: only for the progress text (best so far).

    Returns
    -------
    One row per grid point in grid order: the grid keys, ``status``,
    ``objective``, ``message``, the summary entries of ``solve_point`` and
    ``seconds`` (wall time of the point where it ran).  A point whose
    ``solve_point`` raised has status ``'failed'`` and the exception as
    message; it is written to ``out`` like any other and not retried on a
    rerun (delete its row to retry it).

    If the executor itself fails (a worker process dies, a pickling error),
    the sweep raises after writing every row it received; rerun with the
    same ``out`` to continue.
    """
    keys = list(grid)
    points = grid_points(grid)
    if not points:
        raise ValueError(f"the sweep grid {dict(grid)} has no points; give every name at least one value")
    store = _ResultFile(out, keys) if out is not None else None
    finished = store.load() if store is not None else {}
    pending = [point for point in points if _key(point, keys) not in finished]
    if warm_start:
        lines: dict[tuple, list[dict]] = {}
        for point in pending:
            lines.setdefault(_key(point, keys[:-1]), []).append(point)
        chains = list(lines.values())
    else:
        chains = [[point] for point in pending]

    own_pool = None
    if executor is None and jobs is not None and jobs > 1:
        executor = own_pool = ProcessPoolExecutor(jobs)
    elif executor is None:
        executor = _InlineExecutor()
    # In this process a chain runs to its end before the next starts; elsewhere all start at once.
    concurrent = 1 if isinstance(executor, _InlineExecutor) else len(chains)
    unstarted = list(range(len(chains)))[::-1]
    running: dict[Future, tuple[int, int, Any]] = {}
    rows: dict[tuple, dict] = {}
    bar = Progress(len(pending), "sweep", enabled=progress)

    def executor_failure(point: dict, exc: Exception) -> RuntimeError:
        keep = (f"finished rows are in {out}, rerun with the same out= to resume" if out is not None
                else "give out= a file to keep finished rows across such failures")
        return RuntimeError(f"the executor failed on {describe_point(point)} ({type(exc).__name__}: {exc}); {keep}")

    def submit(chain: int, position: int, warm: Any) -> None:
        point = chains[chain][position]
        try:
            future = executor.submit(solve_one, solve_point, point, warm, screen)
        except Exception as exc:
            raise executor_failure(point, exc) from exc
        running[future] = (chain, position, warm)

    clean_exit = False
    try:
        while unstarted and len(running) < concurrent:
            submit(unstarted.pop(), 0, None)
        while running:
            done, _ = wait(list(running), return_when=FIRST_COMPLETED)
            for future in sorted(done, key=lambda item: running[item][:2]):
                chain, position, warm_in = running.pop(future)
                point = chains[chain][position]
                try:
                    row, warm_out = future.result()
                except Exception as exc:
                    raise executor_failure(point, exc) from exc
                rows[_key(point, keys)] = row
                if store is not None:
                    store.append(row)
                bar.advance(status=_status_text([*finished.values(), *rows.values()], sense, keys))
                if position + 1 < len(chains[chain]):
                    submit(chain, position + 1, warm_in if warm_out is None else warm_out)
                elif unstarted:
                    submit(unstarted.pop(), 0, None)
        clean_exit = True
    finally:
        for future in running:
            future.cancel()
        bar.close()
        if own_pool is not None:
            own_pool.shutdown(wait=clean_exit, cancel_futures=True)

    ordered = []
    for point in points:
        key = _key(point, keys)
        ordered.append({**(rows[key] if key in rows else finished[key]), **point})
    table = pd.DataFrame(ordered)
    table["message"] = table["message"].fillna("")  # an empty message reads back from CSV as NaN
    return _order_columns(table, keys)
