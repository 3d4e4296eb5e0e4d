"""The results folder's format marker: which tool wrote a folder, and in which format version.

A results folder holds ``_wtsj.json`` (``{"format": "wtsj-results", "version": N}``), written once
by the first run. Readers and the job refuse a folder without it (another tool's folder, or files
that merely look like tables) and a folder of another format version, with a one-line reason.
"""
from __future__ import annotations

import json
import os
import uuid

from jobs.runtime import s3
from jobs.runtime.storage import bucket_and_key, current_settings, is_object_store, listing_prefix, local_folder

FORMAT_NAME = "wtsj-results"
FORMAT_VERSION = 6  # 6: sequence ids are library-relative paths without suffix
MARKER = "_wtsj.json"
# Names a folder may hold before the first run claims it (an empty folder, or one a failed first
# claim left): everything else means another tool's data.
_CLAIMABLE = {MARKER, ".DS_Store"}


class FolderFormatError(ValueError):
    """The results folder was written by another tool or another format version."""


def check_folder(out) -> None:
    """Check that ``out`` is a results folder of this format version.

    Parameters
    ----------
    out : str or Path
        An existing results folder.

    Raises
    ------
    FolderFormatError
        No marker (another tool's folder, or a folder of an older format), or another version.
    """
    if is_object_store(out):
        _check_info(out, f"{out}/{MARKER}", _object_marker(out))
        return
    out = local_folder(out)
    marker = out / MARKER
    if not marker.is_file():
        found = sorted(p.name for p in out.iterdir())[:5] if out.is_dir() else []
        raise FolderFormatError(
            f"{out} is not a results folder of wtsj all-pairs (no {MARKER}; it holds "
            f"{', '.join(found) or 'nothing'})")
    try:
        text = marker.read_text(encoding="utf-8")
    except OSError as exc:
        raise FolderFormatError(f"{marker} is unreadable ({exc}): not a results folder of wtsj") from None
    _check_info(out, marker, text)


def _object_marker(out) -> str:
    bucket, key = bucket_and_key(out, MARKER)
    found = s3.get(current_settings(), bucket, key)
    if found is None:
        listed = s3.list_objects(current_settings(), *listing_prefix(out), limit=5)
        names = [item.key.rsplit("/", 1)[-1] for item in listed]
        raise FolderFormatError(f"{out} is not a results folder of wtsj all-pairs (no {MARKER}; it holds "
                                f"{', '.join(names) or 'nothing'})")
    return found[0].decode("utf-8", errors="replace")


def _check_info(out, marker, text: str) -> None:
    try:
        info = json.loads(text)
        name, version = info["format"], int(info["version"])
    except (ValueError, KeyError, TypeError) as exc:
        raise FolderFormatError(f"{marker} is unreadable ({exc}): not a results folder of wtsj") from None
    if name != FORMAT_NAME:
        raise FolderFormatError(f"{out} holds format {name!r}, not {FORMAT_NAME!r}: give a new folder with --out")
    if version != FORMAT_VERSION:
        raise FolderFormatError(
            f"{out} was written in results format version {version}; this wtsj reads and writes version "
            f"{FORMAT_VERSION}: run the job into a new folder with --out")


def claim_folder(out) -> None:
    """Create ``out`` as a results folder (marker included), or check an existing one.

    Parameters
    ----------
    out : str or Path
        Results folder; created if missing. An existing folder must be empty or hold the marker.

    Raises
    ------
    FolderFormatError
        The folder holds another tool's files, or another format version.
    """
    if is_object_store(out):
        _claim_object_folder(out)
        return
    out = local_folder(out)
    out.mkdir(parents=True, exist_ok=True)
    if (out / MARKER).is_file():
        check_folder(out)
        return
    foreign = sorted(p.name for p in out.iterdir() if p.name not in _CLAIMABLE)
    if foreign:
        raise FolderFormatError(
            f"{out} is not empty and is not a results folder of wtsj (it holds {', '.join(foreign[:5])}): "
            f"give an empty or new folder with --out")
    tmp = out / f".{MARKER}.{uuid.uuid4().hex}"
    tmp.write_text(json.dumps({"format": FORMAT_NAME, "version": FORMAT_VERSION}) + "\n", encoding="utf-8")
    os.replace(tmp, out / MARKER)  # atomic: a reader sees no marker or the whole marker


def _claim_object_folder(out) -> None:
    settings = current_settings()
    bucket, key = bucket_and_key(out, MARKER)
    if s3.get(settings, bucket, key) is None:
        _, prefix = listing_prefix(out)
        listed = s3.list_objects(settings, bucket, prefix, limit=6)
        foreign = sorted({item.key[len(prefix):].split("/")[0] for item in listed})
        foreign = [name for name in foreign if name not in _CLAIMABLE]
        if foreign:
            raise FolderFormatError(
                f"{out} is not empty and is not a results folder of wtsj (it holds {', '.join(foreign[:5])}): "
                f"give an empty or new prefix with --out")
        body = (json.dumps({"format": FORMAT_NAME, "version": FORMAT_VERSION}) + "\n").encode()
        s3.put(settings, bucket, key, body, if_none_match=True)  # one of racing first runs writes it
    check_folder(out)
