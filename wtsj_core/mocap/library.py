"""A motion library on disk: finding its sequences and loading one as features."""
from __future__ import annotations

from collections.abc import Iterator
from os import PathLike
from pathlib import Path

import numpy as np

from .amc import read_amc
from .asf import read_asf
from .bvh import read_bvh
from .features import geometric_features
from .motion import Motion

MOTION_SUFFIXES = (".amc", ".bvh")


def iter_library(root: str | PathLike[str]) -> Iterator[tuple[str, Path]]:
    """Every motion file under ``root``, in sorted order.

    Works for the CMU tree (``subjects/NN/NN_MM.amc`` beside ``NN.asf``) and for a flat folder;
    AMC and BVH files are both listed (suffix case-insensitive); hidden files and folders
    (``.name``) are skipped.

    Parameters
    ----------
    root : str or path-like
        The library folder.

    Yields
    ------
    seq_id : str
        The file's stem, e.g. ``"02_07"``.
    path : pathlib.Path
        The motion file.

    Raises
    ------
    FileNotFoundError
        If ``root`` is not a folder.
    ValueError
        If two files share a sequence id (e.g. ``02_07.amc`` and ``02_07.bvh``).
    """
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"motion library folder not found: {root}")
    files = sorted((path.stem, path) for path in root.rglob("*")
                   if path.suffix.lower() in MOTION_SUFFIXES and path.is_file()
                   and not any(part.startswith(".") for part in path.relative_to(root).parts))
    for (seq_id, path), (next_id, next_path) in zip(files, files[1:]):
        if seq_id == next_id:
            raise ValueError(f"duplicate sequence id {seq_id!r}: {path} and {next_path}")
    yield from files


def find_skeleton(amc_path: str | PathLike[str]) -> Path:
    """The ASF file of an AMC file's subject: ``NN.asf`` beside ``NN_MM.amc``.

    Parameters
    ----------
    amc_path : str or path-like
        The motion file.

    Returns
    -------
    pathlib.Path
        ``<subject>.asf`` in the same folder, where the subject is the stem up to the first
        ``_``; failing that, the folder's only ``.asf`` file.

    Raises
    ------
    FileNotFoundError
        If there is no such file, or several candidates and none named after the subject.
    """
    amc_path = Path(amc_path)
    subject = amc_path.stem.split("_", 1)[0]
    named = amc_path.with_name(f"{subject}.asf")
    if named.is_file():
        return named
    candidates = sorted(amc_path.parent.glob("*.asf"))
    if len(candidates) == 1:
        return candidates[0]
    raise FileNotFoundError(f"no skeleton {named.name} beside {amc_path}")


def load_motion(path: str | PathLike[str], asf_path: str | PathLike[str] | None = None) -> Motion:
    """Read an AMC (with its ASF) or BVH file into joint positions.

    Parameters
    ----------
    path : str or path-like
        ``.amc`` or ``.bvh`` file.
    asf_path : str or path-like, optional
        Skeleton for an AMC file; found with :func:`find_skeleton` if omitted. Ignored for BVH.

    Returns
    -------
    Motion
    """
    path = Path(path)
    if path.suffix.lower() == ".bvh":
        return read_bvh(path)
    return read_amc(path, read_asf(asf_path if asf_path is not None else find_skeleton(path)))


def load_features(amc_path: str | PathLike[str],
                  asf_path: str | PathLike[str] | None = None) -> np.ndarray:
    """The normalized feature sequence of one motion file.

    Parameters
    ----------
    amc_path : str or path-like
        ``.amc`` file (a ``.bvh`` file also works).
    asf_path : str or path-like, optional
        The subject's skeleton; by default ``NN.asf`` beside the AMC file.

    Returns
    -------
    ndarray, shape (n_frames, 30), float32
        Values in ``[0, 1]``, columns in ``FEATURE_NAMES`` order.

    Raises
    ------
    MocapParseError
        For malformed input (never a partial sequence).
    FileNotFoundError
        If a file, or the skeleton beside the AMC file, is missing.
    """
    return geometric_features(load_motion(amc_path, asf_path))
