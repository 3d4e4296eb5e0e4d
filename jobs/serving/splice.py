"""Turning a stored connection into motion: ``wtsj splice A B`` writes A, then B from the cut.

The connection is one of the pair's maximal connections in a results folder (by number, by
transition family, or by default the representative of the highest-scoring family). Its cut is
:func:`wtsj_core.best_cut` on :func:`wtsj_core.best_path` through the stored library-rate
features; it is mapped to each file's own frames, and :func:`wtsj_core.mocap.splice` joins the
two source files there. The output is a file of the sources' rig (BVH, or AMC for A's ASF).

Each recording is read as it was ingested: from the files on record (an AMC file with the ASF
it was ingested with), which must be unchanged (:func:`jobs.results_folder.file_identity.changed_files`, the
job's own rule), and with the up axis and joint map of its ``ingest_key`` unless the caller
gives others.
"""
from __future__ import annotations

import os
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from jobs.runtime.config import ConfigError, IngestConfig
from jobs.results_folder.file_identity import changed_files, recorded_identity, recording_files
from jobs.results import QueryError, library_ids, read_features, read_table, resolve_run, resolve_sequence_id, \
    sequence_rows, source_of
from wtsj_core import best_cut, best_path
from wtsj_core.mocap import ChannelMotion, check_same_rig, read_channel_motion, source_frames, splice
from wtsj_core.mocap.channel_resample import resample_channels
from wtsj_core.mocap.frame_rate import same_rate
from wtsj_core.mocap.splice import fade_blend_frames, joint_speed, pair_up_axis
from wtsj_core.mocap.body import body_point_indices


@dataclass(frozen=True)
class SpliceSource:
    """A sequence's recording as it was ingested: its files and the settings its features were made with.

    Attributes
    ----------
    path : Path
        The motion file (``source`` on record).
    skeleton : Path or None
        The ASF of an AMC file, as on record (None for BVH).
    up : {"auto", "y", "z"}
        The up axis setting of its ingest.
    joint_map : dict of str to str
        The joint map of its ingest (body point -> joint name).
    """

    path: Path
    skeleton: Path | None
    up: str = "auto"
    joint_map: dict = field(default_factory=dict)


def ingest_settings(key: str | None) -> tuple[str, dict]:
    """The up axis and joint map of a ``sequences`` row's ``ingest_key``.

    Parameters
    ----------
    key : str or None
        :meth:`jobs.runtime.config.IngestConfig.key`; None (not recorded) means the defaults.

    Returns
    -------
    up : {"auto", "y", "z"}
    joint_map : dict of str to str

    Raises
    ------
    QueryError
        For a key :meth:`jobs.runtime.config.IngestConfig.key` does not write.
    """
    if key is None or key != key:  # None or NaN: not recorded
        return "auto", {}
    try:
        settings = IngestConfig.from_key(str(key))
    except ConfigError as exc:
        raise QueryError(str(exc)) from None
    return settings.up, dict(settings.joint_map)


@dataclass(frozen=True)
class SplicePlan:
    """Which connection is spliced and where the cut is, in library and file frames.

    Attributes
    ----------
    a, b : str
        The sequences: A plays first.
    number : int
        The connection's number among the pair's connections (``wtsj splice --list``).
    family : int
        Its transition family.
    connection : tuple of int
        ``(a_start, a_end, b_start, b_end)`` at the library rate.
    cut : tuple of int
        ``(a, b)`` matched frames at the library rate (:func:`wtsj_core.best_cut`).
    file_cut : tuple of int
        The same frames in the source files' own frame numbers.
    sources : tuple of Path
        The two source files.
    """

    a: str
    b: str
    number: int
    family: int
    connection: tuple
    cut: tuple
    file_cut: tuple
    sources: tuple


@dataclass(frozen=True)
class SpliceResult:
    """What ``wtsj splice`` wrote.

    Attributes
    ----------
    plan : SplicePlan
    output : Path
        The motion file.
    frames : int
        Its frame count: ``file_cut[0] + 1 + (frames of B - file_cut[1] - 1)``.
    frame_rate : float
        Its frames per second (the sources').
    blend_frames : int
        Frames after the cut the seam offset fades over.
    skeleton : Path or None
        The ASF the AMC output is for (None for BVH).
    motion : ChannelMotion
        The spliced motion.
    up : {"y", "z"}
        The files' up axis.
    blend_asked : int
        The blend length asked for (``blend_frames`` is longer when the seam needed it).
    b_frame_rate : float
        B's own frame rate (B is resampled to A's when they differ).
    settings : tuple of SpliceSource
        A's and B's files and the up axis setting and joint map each was read with.
    """

    plan: SplicePlan
    output: Path
    frames: int
    frame_rate: float
    blend_frames: int
    skeleton: Path | None
    motion: ChannelMotion
    up: str = "y"
    blend_asked: int = 0
    b_frame_rate: float = 0.0
    settings: tuple = ()


def pair_rows(out, a: str, b: str, params) -> pd.DataFrame:
    """The pair's connections as ``wtsj splice --list`` numbers them (rows = A).

    Parameters
    ----------
    out : str or Path
        Results folder.
    a, b : str
        Two different library sequences.
    params : RunParams

    Returns
    -------
    pandas.DataFrame
        ``number, family, representative, a_start, a_end, b_start, b_end, score, time_scale``,
        sorted by the A interval, then the B interval; ``number`` is the row position.
    """
    rows = sequence_rows(out, a, params)
    rows = rows[rows.seq == b].reset_index(drop=True)
    return pd.DataFrame({
        "number": np.arange(len(rows), dtype=np.int64), "family": rows.family.astype(np.int64),
        "representative": rows.representative.astype(bool),
        "a_start": rows.query_start, "a_end": rows.query_end, "b_start": rows.seq_start, "b_end": rows.seq_end,
        "score": rows.score, "time_scale": rows.time_scale})


def choose_connection(rows: pd.DataFrame, a: str, b: str, family: int | None, number: int | None) -> pd.Series:
    """The connection to splice: by number, by family (its representative), or the best family's.

    Parameters
    ----------
    rows : pandas.DataFrame
        :func:`pair_rows`.
    a, b : str
        The sequences (for messages).
    family, number : int or None
        At most one of them; neither picks the representative of the highest-scoring family.

    Returns
    -------
    pandas.Series
        One row of ``rows``.

    Raises
    ------
    QueryError
        No connection, or no such number or family.
    """
    if not len(rows):
        raise QueryError(f"{a} and {b} have no connection to splice")
    if number is not None:
        if not 0 <= number < len(rows):
            raise QueryError(f"{a} x {b} has connections 0 to {len(rows) - 1}, not {number}")
        return rows.iloc[number]
    representatives = rows[rows.representative]
    if family is not None:
        chosen = representatives[representatives.family == family]
        if not len(chosen):
            raise QueryError(f"{a} x {b} has families 0 to {int(rows.family.max())}, not {family}")
        return chosen.iloc[0]
    return representatives.sort_values(["score", "number"], ascending=[False, True], kind="stable").iloc[0]


def recorded_source(out, seq_id: str, params) -> SpliceSource:
    """A library sequence's files and ingest settings as on record, checked against the files now.

    Parameters
    ----------
    out : str or Path
        Results folder.
    seq_id : str
        A library sequence under ``params``.
    params : RunParams
        The parameter set (its current version of ``seq_id`` is read).

    Returns
    -------
    SpliceSource

    Raises
    ------
    QueryError
        No file on record, the file gone, or a file it is read from (an AMC file's ASF too)
        changed since it was ingested, by the job's own rule
        (:func:`jobs.results_folder.file_identity.changed_files`): the features and the connections were made
        from the files as they were.
    """
    version = params.library[seq_id]
    rows = read_table(out, "sequences", columns=["seq_id", "version", "source", "size", "mtime_ns", "sha256",
                                                 "other_files", "ingest_key", "run_id"],
                      filters=[("seq_id", "=", seq_id), ("version", "=", int(version))])
    rows = rows[rows.run_id.isin(params.state.done_runs)]
    if not len(rows):
        raise QueryError(f"sequence {seq_id!r} has no source file on record")
    row = rows.iloc[0]
    recorded = recorded_identity(row)
    source = Path(recorded[0].path)
    if not source.is_file():
        raise QueryError(f"{seq_id}: its file {source} is gone; run `wtsj all-pairs` again")
    files = recording_files(source)
    changed = changed_files(recorded, files)
    if changed:
        was = [entry.path for entry in recorded]
        if list(files) != was:  # a skeleton appeared, vanished or is another file
            raise QueryError(f"{seq_id} was joined from {', '.join(was)} but is read from {', '.join(files)} now; "
                             "run `wtsj all-pairs` again")
        what = " and ".join(path if path == was[0] else f"its skeleton {path}" for path in changed)
        raise QueryError(f"{seq_id}: {what} changed since it was joined; run `wtsj all-pairs` again")
    up, joint_map = ingest_settings(row.ingest_key)
    return SpliceSource(source, Path(recorded[1].path) if len(recorded) > 1 else None, up, joint_map)


def checked_sources(out, a: str, b: str, params, *, family: int | None = None,
                    number: int | None = None) -> tuple[SpliceSource, SpliceSource]:
    """Check a splice request and return the two recordings as on record.

    Parameters
    ----------
    out : str or Path
        Results folder.
    a, b : str
        The sequences; they must differ and be library sequences under ``params``.
    params : RunParams
        The parameter set.
    family, number : int, optional
        At most one of them.

    Returns
    -------
    tuple of SpliceSource
        The recordings of ``a`` and ``b`` (:func:`recorded_source`), every file present and
        unchanged since they were joined.

    Raises
    ------
    QueryError
        The same sequence twice, both a family and a number, an unknown sequence, or a file
        missing or changed.
    """
    if a == b:
        raise QueryError(f"splice needs two different sequences, got {a!r} twice")
    if family is not None and number is not None:
        raise QueryError("give a family or a connection number, not both")
    library = library_ids(out, params)
    for seq_id in (a, b):
        named = resolve_sequence_id(out, seq_id, params, library)
        if named != seq_id:
            raise QueryError(f"{seq_id!r} is not a sequence id (it names {named!r})")
    return recorded_source(out, a, params), recorded_source(out, b, params)


def plan_splice(out, a: str, b: str, params, *, family: int | None = None,
                number: int | None = None, sources: tuple | None = None, room_seconds: float = 0.0) -> SplicePlan:
    """Pick the connection of ``a`` x ``b`` and find its cut.

    Parameters
    ----------
    out : str or Path
        Results folder.
    a, b : str
        Two different library sequences; ``a`` plays first.
    params : RunParams
        The parameter set (:func:`jobs.results.resolve_run`).
    family, number : int, optional
        As for :func:`choose_connection`.
    sources : tuple of SpliceSource, optional
        The two recordings from :func:`checked_sources`, if the caller already has them.
    room_seconds : float, optional
        Time B should still play after the cut (the blend): the cut is the best one among the
        path's pairs that leave B that long, or the plain best cut if none does.

    Returns
    -------
    SplicePlan

    Raises
    ------
    QueryError
        Unknown sequences, no connection, or a source file missing or changed.
    """
    if sources is None:
        sources = checked_sources(out, a, b, params, family=family, number=number)
    row = choose_connection(pair_rows(out, a, b, params), a, b, family, number)
    connection = tuple(int(row[c]) for c in ("a_start", "a_end", "b_start", "b_end"))
    features = read_features(out, [a, b], versions=params.library, runs=params.state.done_runs)
    path, _ = best_path(features[a], features[b], connection, params.eps)
    room = int(np.ceil(room_seconds * params.frame_rate))
    roomy = path[path[:, 1] <= len(features[b]) - 1 - room]
    cut = best_cut(features[a], features[b], roomy if len(roomy) else path)
    file_cut = []
    for seq_id, frame in zip((a, b), cut):
        rate, count = source_of(params.state.current, seq_id, params.frame_rate)
        file_cut.append(int(source_frames(frame, rate, params.frame_rate, None if count != count else count)))
    return SplicePlan(a, b, int(row.number), int(row.family), connection, tuple(cut), tuple(file_cut),
                      tuple(source.path for source in sources))


def default_output(a: str, b: str, suffix: str) -> Path:
    """``A_to_B`` plus the suffix, from the ids' last parts (``subjects/02/02_01`` gives ``02_01``).

    Characters other than letters, digits, ``-`` and ``_`` become ``_``.

    Parameters
    ----------
    a, b : str
        Sequence ids.
    suffix : str
        ``".bvh"`` or ``".amc"``.

    Returns
    -------
    pathlib.Path
    """
    safe = lambda text: re.sub(r"[^A-Za-z0-9_-]", "_", text.rsplit("/", 1)[-1])  # noqa: E731
    return Path(f"{safe(a)}_to_{safe(b)}{suffix}")


def blend_frame_count(blend_seconds: float, frame_rate: float) -> int:
    """Frames of a blend of ``blend_seconds`` at ``frame_rate`` (rounded).

    Parameters
    ----------
    blend_seconds : float
        Seconds, >= 0.
    frame_rate : float
        Frames per second.

    Returns
    -------
    int
    """
    return int(round(blend_seconds * frame_rate))


def splice_sequences(out, a: str, b: str, output, *, family: int | None = None, number: int | None = None,
                     blend_frames: int | None = None, blend_seconds: float = 0.25, fixed_blend: bool = False,
                     joint_map=None, up: str | None = None, eps=None, l=None, delta=None,
                     params=None) -> SpliceResult:
    """Write the motion that plays ``a`` up to the cut and continues with ``b``.

    Parameters
    ----------
    out : str or Path
        Results folder.
    a, b : str
        Library sequences of one rig (ids, or names :func:`jobs.results.resolve_sequence_id`
        resolves); ``a`` plays first.
    output : str or Path or None
        The file to write: ``.bvh`` for BVH sources, ``.amc`` for ASF/AMC sources; None writes
        :func:`default_output` in the working folder.
    family, number : int, optional
        Which connection (:func:`choose_connection`).
    blend_frames : int, optional
        Frames to blend over; default ``blend_seconds`` at the sources' rate.
    blend_seconds : float, optional
        The blend's length when ``blend_frames`` is not given.
    fixed_blend : bool, optional
        Keep that length. By default a blend (not a hard cut) is lengthened when the offset at the cut is large,
        so that the fade moves no joint faster than the two recordings' 99th-percentile joint
        speed (:func:`wtsj_core.mocap.splice.fade_blend_frames`).
    joint_map : mapping, optional
        Body point -> joint name for both files; default: each sequence's own, as it was ingested.
    up : {"auto", "y", "z"}, optional
        The files' up axis; default: each sequence's setting as it was ingested. ``"auto"``
        finds each file's own (:func:`wtsj_core.mocap.detect_up_axis`); A's and B's must agree.
    eps, l, delta : optional
        Parameter set.
    params : RunParams, optional
        The parameter set already resolved (:func:`jobs.results.resolve_run`), instead of
        ``eps``, ``l``, ``delta``: a caller making many splices reads the runs once, and every
        splice sees the same library.

    Returns
    -------
    SpliceResult

    Raises
    ------
    QueryError
        As :func:`plan_splice`, or an output suffix that does not match the sources.
    SpliceError
        Sequences of different rigs or up axes (one line). B at another frame rate is resampled
        to A's (:func:`wtsj_core.mocap.channel_resample.resample_channels`).
    MocapParseError
        A source file that no longer parses, or a joint map that misses a body point.
    """
    if params is None:
        params = resolve_run(out, eps, l, delta)
    elif (eps, l, delta) != (None, None, None):
        raise ValueError("give a resolved parameter set or eps, l and delta, not both")
    library = library_ids(out, params)
    a, b = (resolve_sequence_id(out, name, params, library) for name in (a, b))
    sources = checked_sources(out, a, b, params, family=family, number=number)
    settings = tuple(SpliceSource(s.path, s.skeleton, s.up if up is None else up,
                                  s.joint_map if joint_map is None else dict(joint_map)) for s in sources)
    motion_a, motion_b = (read_channel_motion(s.path, s.skeleton) for s in sources)  # the files on record
    b_rate = motion_b.frame_rate
    motion_b = resample_channels(motion_b, motion_a.frame_rate)  # the output plays at A's rate
    check_same_rig(motion_a, motion_b)  # before looking for a connection: the plainer reason
    asked_seconds = blend_seconds if blend_frames is None else blend_frames / motion_a.frame_rate
    plan = plan_splice(out, a, b, params, family=family, number=number, sources=sources, room_seconds=asked_seconds)
    rig = motion_a.rig
    output = default_output(a, b, rig.suffix) if output is None else Path(output)
    if output.suffix.lower() != rig.suffix:
        kind = "BVH" if rig.format == "bvh" else "ASF/AMC"
        raise QueryError(f"{a} is {kind}: the output must be a {rig.suffix} file, not {output.name}")
    positions, positions_b = motion_a.positions(), motion_b.positions()
    anchors = body_point_indices(positions, settings[0].joint_map)
    anchors_b = body_point_indices(positions_b, settings[1].joint_map)
    axis = pair_up_axis(positions, positions_b, anchors, anchors_b, up_a=settings[0].up, up_b=settings[1].up)
    # B's cut in its frames at A's rate (its own file frame when B was not resampled).
    cut_b = plan.file_cut[1] if same_rate(b_rate, motion_a.frame_rate) else int(
        source_frames(plan.cut[1], motion_a.frame_rate, params.frame_rate, motion_b.n_frames))
    if blend_frames is None:
        blend_frames = blend_frame_count(blend_seconds, motion_a.frame_rate)
    asked = blend_frames
    if not fixed_blend and blend_frames > 0:  # 0 asks for a hard cut
        speed = joint_speed(positions.positions, positions_b.positions)
        blend_frames = fade_blend_frames(motion_a, motion_b, plan.file_cut[0], cut_b, anchors=anchors,
                                         up=axis, blend_frames=blend_frames, max_speed=speed)
    spliced = splice(motion_a, motion_b, plan.file_cut[0], cut_b, anchors=anchors, up=axis, blend_frames=blend_frames)
    write_atomically(spliced, output)
    skeleton = Path(rig.asf) if rig.format == "amc" and rig.asf else None
    tail = motion_b.n_frames - cut_b - 1
    return SpliceResult(plan, output, spliced.n_frames, spliced.frame_rate, min(blend_frames, tail), skeleton,
                        spliced, "xyz"[axis], min(asked, tail), b_rate, settings)


def write_atomically(motion: ChannelMotion, output: Path) -> None:
    """Write a motion file under a temporary name in its folder, then rename it into place.

    A reader (or another splice writing the same name) never sees half a file.

    Parameters
    ----------
    motion : ChannelMotion
        The motion.
    output : Path
        The file.

    Returns
    -------
    None
    """
    output.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=f".{output.name}.", suffix=".tmp", dir=output.parent)
    os.close(handle)
    try:
        motion.write(temporary)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)  # as a plain open() would create it
        os.replace(temporary, output)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
