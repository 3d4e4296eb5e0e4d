"""What identifies a recording's content: every file it is read from, by size and mtime (cheap) and SHA-256 (sure).

A file on S3 (an ``s3a://`` URI) is identified the same way: its size and its ``Last-Modified``
time stand for the cheap check, the SHA-256 of its bytes for the sure one.

A recording is read from one file (BVH, feature file) or several (an AMC file and its ASF
skeleton: :func:`wtsj_core.mocap.library.recording_files`). The ingest records the identity
of each of them on the sequence's row; the next run and ``wtsj splice`` compare it with the
files as they are now (:func:`changed_files`), so editing a skeleton changes every recording
read with it.
"""
from __future__ import annotations

import hashlib
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

from jobs.runtime import s3
from jobs.runtime.storage import bucket_and_key, current_settings, is_object_store


class FileIdentity(NamedTuple):
    """One file of a recording as it was read."""

    path: str
    size: int  # bytes, -1 if it could not be read
    mtime_ns: int  # -1 if it could not be read
    sha256: str | None  # hex digest of the content, None if it could not be read


def file_stat(path) -> tuple[int, int]:
    """Return ``(size in bytes, mtime in ns)`` of a file, or ``(-1, -1)`` if it cannot be read."""
    if is_object_store(str(path)):
        try:
            found = s3.head(current_settings(), *bucket_and_key(str(path)))
        except s3.StoreError:
            return -1, -1
        return (-1, -1) if found is None else object_stat(found[0])
    try:
        st = Path(path).stat()
    except OSError:
        return -1, -1
    return int(st.st_size), int(st.st_mtime_ns)


def file_sha256(path) -> str | None:
    """Return the SHA-256 hex digest of a file's content, or None if it cannot be read."""
    if is_object_store(str(path)):
        try:
            found = s3.get(current_settings(), *bucket_and_key(str(path)))
        except s3.StoreError:
            return None
        return None if found is None else hashlib.sha256(found[0]).hexdigest()
    digest = hashlib.sha256()
    try:
        with open(path, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                digest.update(chunk)
    except OSError:
        return None
    return digest.hexdigest()


def recording_files(source) -> tuple[str, ...]:
    """The files a recording is read from, the source first (an AMC file, then its ASF).

    Parameters
    ----------
    source : str or Path
        The library file of the sequence.

    Returns
    -------
    tuple of str
    """
    from wtsj_core.mocap.library import recording_files as files_of

    if is_object_store(str(source)):
        return object_recording_files(str(source))
    return tuple(str(path) for path in files_of(source))


def object_stat(info: s3.ObjectInfo) -> tuple[int, int]:
    """``(size, Last-Modified in ns)`` of an object of a listing or a HEAD: its cheap identity."""
    return int(info.size), int(round(info.last_modified.timestamp() * 1e9))


def object_recording_files(uri: str) -> tuple[str, ...]:
    """:func:`recording_files` of an object: an AMC object's skeleton is found as on a disk.

    ``NN.asf`` beside ``NN_MM.amc`` (one HEAD), else the folder's only ``.asf`` object.
    """
    if not uri.lower().endswith(".amc"):
        return (uri,)
    settings = current_settings()
    bucket, key = bucket_and_key(uri)
    folder, _, name = key.rpartition("/")
    named = f"{folder}/{name.split('_', 1)[0]}.asf" if folder else f"{name.split('_', 1)[0]}.asf"
    if s3.head(settings, bucket, named) is not None:
        return uri, f"s3a://{bucket}/{named}"
    prefix = f"{folder}/" if folder else ""
    candidates = [item.key for item in s3.list_objects(settings, bucket, prefix)
                  if "/" not in item.key[len(prefix):] and item.key.lower().endswith(".asf")]
    return (uri, f"s3a://{bucket}/{candidates[0]}") if len(candidates) == 1 else (uri,)


def recording_identity(files: Sequence) -> tuple[FileIdentity, ...]:
    """The identity of a recording: size, mtime and SHA-256 of each of its files.

    Parameters
    ----------
    files : sequence of str or Path
        :func:`recording_files`, the source first.

    Returns
    -------
    tuple of FileIdentity
        One per file, in order.
    """
    return tuple(FileIdentity(str(path), *file_stat(path), file_sha256(path)) for path in files)


def recorded_identity(row) -> tuple[FileIdentity, ...]:
    """The identity a ``sequences`` row records: its ``source`` and then its ``other_files``.

    Parameters
    ----------
    row : mapping or pandas.Series
        With ``source``, ``size``, ``mtime_ns`` and ``sha256``; ``other_files`` (a list of
        ``{path, size, mtime_ns, sha256}``) may be missing or None for a one-file recording.

    Returns
    -------
    tuple of FileIdentity
    """
    sha = row["sha256"]
    identity = [FileIdentity(str(row["source"]), int(row["size"]), int(row["mtime_ns"]),
                             None if sha is None or sha != sha else str(sha))]
    others = row.get("other_files") if hasattr(row, "get") else None
    for entry in [] if others is None or isinstance(others, float) else list(others):  # NaN: no list
        identity.append(FileIdentity(str(entry["path"]), int(entry["size"]), int(entry["mtime_ns"]),
                                     entry["sha256"]))
    return tuple(identity)


def changed_files(recorded: Sequence[FileIdentity], files: Sequence, stat: tuple[int, int] | None = None) -> list[str]:
    """The files of a recording whose identity is not the recorded one; [] if it is unchanged.

    A file is unchanged if its size and mtime are the recorded ones, or else (touched) if its
    SHA-256 is. A different list of files (a skeleton that appeared, vanished or is another
    file now) counts as changed too.

    Parameters
    ----------
    recorded : sequence of FileIdentity
        As the ingest recorded it (:func:`recorded_identity`).
    files : sequence of str or Path
        The recording's files now (:func:`recording_files`).
    stat : tuple of int, optional
        ``(size, mtime_ns)`` of ``files[0]``, if the caller has just taken it.

    Returns
    -------
    list of str
        The paths that changed, were added or are gone, in order (the recorded ones first).
    """
    now = [str(path) for path in files]
    was = [entry.path for entry in recorded]
    if now != was:
        return [path for path in was if path not in now] + [path for path in now if path not in was]
    changed = []
    for k, (entry, path) in enumerate(zip(recorded, now)):
        current = tuple(stat) if k == 0 and stat is not None else file_stat(path)
        if current == (entry.size, entry.mtime_ns):
            continue
        if entry.sha256 is not None and file_sha256(path) == entry.sha256:
            continue
        changed.append(path)
    return changed
