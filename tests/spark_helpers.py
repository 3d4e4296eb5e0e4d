"""Helpers for the Spark job tests: configs, expected answers from the core, table reads."""
from __future__ import annotations

import itertools
import shutil
from pathlib import Path

import numpy as np

from jobs.runtime.config import load_config
from jobs.pipeline.ingest import library_files
from wtsj_core.feature_file import read_feature_file
from wtsj_core.mocap import FEATURE_DIM
from wtsj_core import l_eps_join
from wtsj_core.mocap import load_features

from .smooth import plant, random_walk


def job_config(library, out, **overrides):
    """The default config pointed at ``library`` / ``out``, with test-sized Spark settings."""
    return load_config(None, library=Path(library), out=Path(out), partitions=4, **overrides)


def library_features(library, frame_rate: float = 120.0) -> dict[str, np.ndarray]:
    """Features of every readable sequence of a library, the way the job reads them."""
    feats = {}
    for seq_id, path in library_files(library):
        try:
            f = read_feature_file(path) if path.suffix == ".npy" else load_features(path, frame_rate=frame_rate)
        except ValueError:
            continue
        if f.shape[1] == FEATURE_DIM:
            feats[seq_id] = f
    return feats


def expected_connections(features: dict, eps, l, pairs=None) -> set[tuple]:
    """Loop the core's pair-wise l_eps_join over every pair: the answer the job must equal."""
    rows = set()
    for a, b in pairs or itertools.combinations(sorted(features), 2):
        for c in l_eps_join(features[a], features[b], eps, l):
            rows.add((a, b, c.p_start, c.p_end, c.q_start, c.q_end, c.score))
    return rows


CONNECTION_KEY = ["seq_a", "seq_b", "a_start", "a_end", "b_start", "b_end", "score"]


def job_connections(spark, out, eps=0.25, l=60, delta=0.1, *, finished: bool = True) -> list[tuple]:
    """The connections a reader of ``out`` sees for one parameter set, as tuples (duplicates kept).

    Read through :mod:`jobs.results` (done runs, current versions). :mod:`jobs.results` signals
    "no finished run" and "broken folder" with the same :class:`~jobs.results.QueryError`, so the
    caller states which one it expects.

    Parameters
    ----------
    spark : pyspark.sql.SparkSession
        Unused; kept so every table reader of the tests takes the same arguments.
    out : str or Path
        Results folder.
    eps, l, delta : float, int, float
        The parameter set.
    finished : bool
        True: a run with these parameters has finished; any ``QueryError`` (no such run, a
        missing, foreign or unreadable folder) fails the test. False: no run with these
        parameters has finished; ``out`` must still be a readable results folder (see
        :func:`assert_no_finished_run`), and the answer is ``[]``.

    Returns
    -------
    list of tuple
        ``CONNECTION_KEY`` values of each visible connection.
    """
    from jobs.results import library_connections, resolve_run

    if not finished:
        assert_no_finished_run(out, eps, l, delta)
        return []
    conns = library_connections(out, resolve_run(out, eps, l, delta))
    return [tuple(int(v) if k > 1 else v for k, v in enumerate(r)) for r in conns[CONNECTION_KEY].itertuples(index=False)]


def assert_no_finished_run(out, eps=0.25, l=60, delta=0.1) -> None:
    """Fail unless ``out`` is a readable results folder in which no run with these parameters counts.

    A run counts when the ``runs`` log holds a ``done`` row and no ``aborted`` row for it. A folder
    whose ``runs`` table has no commit yet (the first run died before it) counts as no run; a
    missing, foreign or other-version folder, or an unreadable ``runs`` table, fails. Readers
    must then refuse the parameter set (:func:`jobs.results.resolve_run` raises ``QueryError``).
    """
    import pytest

    from jobs.results_folder.schemas import RUN_ABORTED, RUN_DONE
    from jobs.results import QueryError, check_results_folder, has_table, read_table, resolve_run

    assert Path(out).is_dir(), f"{out} is not a folder"
    if not has_table(out, "runs"):
        # The marker is checked first: a foreign folder fails with its own message.
        with pytest.raises(QueryError, match="holds no run yet"):
            check_results_folder(out)
    else:
        check_results_folder(out)
        runs = read_table(out, "runs")
        counted = set(runs.run_id[runs.status == RUN_DONE]) - set(runs.run_id[runs.status == RUN_ABORTED])
        same = runs[runs.run_id.isin(sorted(counted)) & np.isclose(runs.eps, eps, rtol=1e-12, atol=0)
                    & (runs.l == l) & np.isclose(runs.delta, delta, rtol=1e-12, atol=0)]
        assert same.empty, f"{out} holds finished runs {sorted(set(same.run_id))} with eps {eps}, l {l}, delta {delta}"
    with pytest.raises(QueryError):
        resolve_run(out, eps, l, delta)


def raw_connections(spark, out, eps=0.25, l=60, delta=0.1) -> list[tuple]:
    """Every row of the ``connections`` table for one parameter set, counted or not (Spark read)."""
    df = spark.read.format("delta").load(str(Path(out) / "connections"))
    df = df.where(f"eps = {eps!r} AND l = {l} AND delta = {delta!r}")
    return [tuple(r) for r in df.select(*CONNECTION_KEY).collect()]


def write_walk_library(folder: Path, n: int, seed: int = 0, length=(300, 600)) -> Path:
    """A synthetic .npy library of smooth walks in which neighbours share planted warped segments."""
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    seqs = [random_walk(rng, int(rng.integers(*length)), 30, 0.012) for _ in range(n)]
    for k in range(1, n):
        seqs[k] = plant(rng, seqs[k - 1], seqs[k], 150, float(rng.uniform(0.75, 1.25)), jitter=0.002)
    for k, seq in enumerate(seqs):
        np.save(folder / f"walk_{k:02d}.npy", seq.astype(np.float32))
    return folder


def growing_library(folder: Path, n: int, seed: int, first: int):
    """A walk library of ``n`` files and a copy that holds its first ``first`` of them.

    Returns
    -------
    tuple
        ``(full, grow, add_rest)``: both folders, and a function that copies the other files in.
    """
    full = write_walk_library(folder / "lib", n, seed=seed)
    grow = folder / "grow"
    grow.mkdir()
    files = sorted(full.glob("*.npy"))
    for f in files[:first]:
        shutil.copy(f, grow / f.name)

    def add_rest() -> None:
        for f in files[first:]:
            shutil.copy(f, grow / f.name)

    return full, grow, add_rest


def delta_versions(out) -> dict[str, int]:
    """Number of commits of each Delta table under ``out``."""
    return {
        p.parent.name: len(list(p.glob("*.json")))
        for p in Path(out).glob("*/_delta_log")
    }
