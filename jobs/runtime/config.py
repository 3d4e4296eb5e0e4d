"""Configuration: TOML files under ``conf/``, validated, with command-line overrides."""
from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass
from pathlib import Path

from jobs.runtime.s3 import S3Settings
from jobs.runtime.storage import is_object_store, parse_folder, settings_with_environment
from wtsj_core.join import METHODS
from wtsj_core.mocap import BODY_POINTS, UP_AXES, check_frame_rate
from wtsj_core.validation import check_delta, check_eps, check_l

def _default_config() -> tuple[Path, Path]:
    """The default config and the folder its relative paths mean: the checkout's, or the package's."""
    checkout = Path(__file__).resolve().parents[2]
    if (checkout / "conf" / "default.toml").is_file():
        return checkout / "conf" / "default.toml", checkout
    # Installed from a wheel: setup.py ships conf/default.toml as jobs/runtime/default.toml; relative
    # paths then mean the working folder.
    return Path(__file__).resolve().parent / "default.toml", Path.cwd()


DEFAULT_CONFIG, _PATHS_ROOT = _default_config()


class ConfigError(ValueError):
    """A configuration file or value is wrong; the message names the key."""


@dataclass(frozen=True)
class JoinConfig:
    """Parameters of the l-epsilon-join."""

    eps: float
    l: int  # frames at the library frame rate (from min_seconds when that is set)
    delta: float
    method: str
    min_seconds: float | None = None  # l given in seconds instead, if set


@dataclass(frozen=True)
class IngestConfig:
    """How recordings become feature sequences: the library frame rate and the skeleton."""

    frame_rate: float = 120.0  # every recording is resampled to this many frames per second
    up: str = "auto"  # the files' up axis: "auto", "y" or "z"
    joint_map: tuple = ()  # (body point, joint name) pairs overriding the rig tables

    def key(self) -> str:
        """A string that changes whenever these settings would change a sequence's features.

        Returns
        -------
        str
            Canonical JSON, recorded on every ``sequences`` row; a run re-ingests rows whose key
            differs, and :meth:`from_key` reads it back.
        """
        return json.dumps({"frame_rate": float(self.frame_rate), "up": self.up,
                           "joints": dict(sorted(self.joint_map))}, sort_keys=True)

    @classmethod
    def from_key(cls, key: str) -> "IngestConfig":
        """The settings a :meth:`key` records.

        Parameters
        ----------
        key : str
            As :meth:`key` writes it.

        Returns
        -------
        IngestConfig

        Raises
        ------
        ConfigError
            For a string :meth:`key` does not write.
        """
        try:
            info = json.loads(key)
            settings = cls(float(info["frame_rate"]), str(info["up"]),
                           tuple(sorted((str(p), str(n)) for p, n in info["joints"].items())))
        except (TypeError, ValueError, KeyError, AttributeError):
            raise ConfigError(f"unknown ingest settings {key!r}") from None
        if settings.key() != key or settings.up not in ("auto", *UP_AXES) or not {
                p for p, _ in settings.joint_map} <= set(BODY_POINTS):
            raise ConfigError(f"unknown ingest settings {key!r}")
        return settings


@dataclass(frozen=True)
class GridConfig:
    """The block grid of the spatial self-join."""

    dims: int
    seed: int


@dataclass(frozen=True)
class SparkConfig:
    """Spark session settings."""

    master: str
    partitions: int
    conf: dict
    ui: str = "auto"  # Spark UI and progress bar: "auto" (when stderr is a terminal), "on" or "off"
    jit: str = "quick"  # the driver JVM's compilers: "quick" (C1), "full" (C1 and C2), "auto" (by run size)


@dataclass(frozen=True)
class RunsConfig:
    """How runs share a results folder."""

    lease_timeout: float  # seconds without a lease renewal after which a run counts as dead
    wait: float  # seconds a run waits for a live run to finish before giving up


@dataclass(frozen=True)
class SpliceConfig:
    """``[splice]``: how ``wtsj splice`` joins two clips."""

    blend_seconds: float = 0.25  # the seam offset fades out over this long after the cut


@dataclass(frozen=True)
class Config:
    """The whole validated configuration."""

    join: JoinConfig
    grid: GridConfig
    spark: SparkConfig
    library: Path | str  # a local folder, or an s3a:// URI
    out: Path | str
    runs: RunsConfig = RunsConfig(600.0, 0.0)
    ingest: IngestConfig = IngestConfig()
    splice: SpliceConfig = SpliceConfig()
    storage: S3Settings = S3Settings()


_SCHEMA = {
    "join": {"eps": (int, float), "l": (int,), "delta": (int, float), "method": (str,),
             "min_seconds": (int, float)},
    "library": {"frame_rate": (int, float)},
    "skeleton": {"up": (str,), "joints": (dict,)},
    "grid": {"dims": (int,), "seed": (int,)},
    "paths": {"library": (str,), "out": (str,)},
    "spark": {"master": (str,), "partitions": (int,), "conf": (dict,), "ui": (str,), "jit": (str,)},
    "runs": {"lease_timeout": (int, float), "wait": (int, float)},
    "splice": {"blend_seconds": (int, float)},
    "storage": {"endpoint": (str,), "region": (str,), "path_style": (bool,)},
}
# Keys a config file may leave out, and their values then (older files predate them).
_OPTIONAL = {"min_seconds": None, "frame_rate": 120.0, "up": "auto", "joints": {}, "ui": "auto", "jit": "quick",
             "blend_seconds": 0.25, "endpoint": "", "region": "", "path_style": False}
_MAX_GRID_DIMS = 6


def load_config(path: str | Path | None = None, **overrides) -> Config:
    """Read and validate a TOML configuration, then apply non-None overrides.

    Parameters
    ----------
    path : str or Path, optional
        TOML file; default ``conf/default.toml``.
    **overrides
        ``eps``, ``l``, ``min_seconds``, ``delta``, ``method``, ``dims``, ``library``, ``out``,
        ``master``, ``partitions``, ``lease_timeout``, ``wait``, ``frame_rate``, ``up``,
        ``joints`` (a dict, e.g. from :func:`read_joint_map`); None means "keep the file's".
        An ``l`` override drops the file's ``min_seconds`` (the last word on the length wins).

    Returns
    -------
    Config
        The validated configuration.

    Raises
    ------
    ConfigError
        Unreadable file, unknown section or key, wrong type, or out-of-range value.
    """
    path = Path(path) if path is not None else DEFAULT_CONFIG
    raw = _read_toml(path, "config file")
    flat = _flatten_checked(raw, path)
    if overrides.get("l") is not None and overrides.get("min_seconds") is None:
        flat["min_seconds"] = None
    flat.update({k: v for k, v in overrides.items() if v is not None})
    return _build(flat, path)


def _read_toml(path: Path, what: str) -> dict:
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"{what} not found: {path}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None


def _flatten_checked(raw: dict, path: Path) -> dict:
    flat = {}
    for section, values in raw.items():
        if section not in _SCHEMA:
            raise ConfigError(f"{path}: unknown section [{section}] (known: {', '.join(_SCHEMA)})")
        if not isinstance(values, dict):
            raise ConfigError(f"{path}: [{section}] must be a table")
        for key, value in values.items():
            if key not in _SCHEMA[section]:
                known = ", ".join(_SCHEMA[section])
                raise ConfigError(f"{path}: unknown key {section}.{key} (known: {known})")
            types = _SCHEMA[section][key]
            if (isinstance(value, bool) and bool not in types) or not isinstance(value, types):
                raise ConfigError(f"{path}: {section}.{key} has the wrong type ({type(value).__name__})")
            flat[key] = value
    for key, value in _OPTIONAL.items():
        flat.setdefault(key, value)
    missing = [f"{s}.{k}" for s, keys in _SCHEMA.items() for k in keys if k not in flat]
    if missing:
        raise ConfigError(f"{path}: missing keys: {', '.join(missing)}")
    return flat


def _checked(key: str, check, value):
    # The core's own argument checks decide; the message gains the config key.
    try:
        return check(value)
    except ValueError as exc:
        raise ConfigError(f"{key}: {exc}") from None


def read_joint_map(path: str | Path) -> dict:
    """Read a joint map file: TOML with ``point = "joint"`` lines, at the top or in ``[skeleton.joints]``.

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    dict of str to str
        Body point -> joint name (checked later with the rest of the config).

    Raises
    ------
    ConfigError
        If the file is missing or not TOML.
    """
    raw = _read_toml(Path(path), "joint map file")
    return raw["skeleton"].get("joints", {}) if isinstance(raw.get("skeleton"), dict) else raw


def _ingest(flat: dict) -> IngestConfig:
    frame_rate = _checked("library.frame_rate", lambda v: check_frame_rate(v, "frame_rate"), flat["frame_rate"])
    if flat["up"] not in UP_AXES:
        raise ConfigError(f"skeleton.up must be one of {', '.join(UP_AXES)}, got {flat['up']!r}")
    joints = flat["joints"]
    if not isinstance(joints, dict):
        raise ConfigError("skeleton.joints must be a table of body point = \"joint name\"")
    for point, name in joints.items():
        if point not in BODY_POINTS:
            raise ConfigError(f"skeleton.joints.{point}: not a body point (known: {', '.join(BODY_POINTS)})")
        if not isinstance(name, str) or not name.strip():
            raise ConfigError(f"skeleton.joints.{point} must be a joint name (a non-empty string)")
    return IngestConfig(frame_rate, flat["up"], tuple(sorted(joints.items())))


def _length(flat: dict, frame_rate: float) -> tuple[int, float | None]:
    seconds = flat["min_seconds"]
    if seconds is None:
        return _checked("join.l", check_l, flat["l"]), None
    if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) or not 0 < seconds < float("inf"):
        raise ConfigError(f"join.min_seconds must be a number of seconds > 0, got {seconds!r}")
    l = max(1, round(seconds * frame_rate))
    return _checked("join.min_seconds", check_l, l), float(seconds)


def _build(flat: dict, path: Path) -> Config:
    eps = _checked("join.eps", check_eps, flat["eps"])
    ingest = _ingest(flat)
    l, min_seconds = _length(flat, ingest.frame_rate)
    delta = _checked("join.delta", check_delta, flat["delta"])
    method = flat["method"]
    if method not in METHODS:
        raise ConfigError(f"join.method must be one of {sorted(METHODS)}, got {method!r}")
    dims, seed, partitions = flat["dims"], flat["seed"], flat["partitions"]
    if isinstance(dims, bool) or not isinstance(dims, int) or not 1 <= dims <= _MAX_GRID_DIMS:
        raise ConfigError(f"grid.dims must be an integer from 1 to {_MAX_GRID_DIMS}, got {dims!r}")
    if isinstance(partitions, bool) or not isinstance(partitions, int) or partitions < 0:
        raise ConfigError(f"spark.partitions must be an integer >= 0, got {partitions!r}")
    lease_timeout, wait = flat["lease_timeout"], flat["wait"]
    if not (isinstance(lease_timeout, (int, float)) and 1 <= lease_timeout < float("inf")):
        raise ConfigError(f"runs.lease_timeout must be a number of seconds >= 1, got {lease_timeout!r}")
    if not (isinstance(wait, (int, float)) and 0 <= wait < float("inf")):
        raise ConfigError(f"runs.wait must be a number of seconds >= 0, got {wait!r}")
    if flat["ui"] not in ("auto", "on", "off"):
        raise ConfigError(f"spark.ui must be \"auto\", \"on\" or \"off\", got {flat['ui']!r}")
    if flat["jit"] not in ("auto", "quick", "full"):
        raise ConfigError(f"spark.jit must be \"auto\", \"quick\" or \"full\", got {flat['jit']!r}")
    for key, value in flat["conf"].items():
        if isinstance(value, dict) or isinstance(value, list):
            raise ConfigError(f"spark.conf.{key} must be a string, number or boolean")
    blend = flat["blend_seconds"]
    if not (isinstance(blend, (int, float)) and not isinstance(blend, bool) and 0 <= blend < float("inf")):
        raise ConfigError(f"splice.blend_seconds must be a number of seconds >= 0, got {blend!r}")
    root = _PATHS_ROOT

    def resolve(key: str, value) -> Path | str:
        try:
            folder = parse_folder(value)
        except ValueError as exc:
            raise ConfigError(f"paths.{key}: {exc}") from None
        return folder if is_object_store(folder) or folder.is_absolute() else root / folder

    return Config(
        JoinConfig(float(eps), int(l), float(delta), method, min_seconds),
        GridConfig(int(dims), int(seed)),
        SparkConfig(str(flat["master"]), int(partitions), dict(flat["conf"]), flat["ui"], flat["jit"]),
        resolve("library", flat["library"]),
        resolve("out", flat["out"]),
        RunsConfig(float(lease_timeout), float(wait)),
        ingest,
        SpliceConfig(float(blend)),
        _storage(flat),
    )


def _storage(flat: dict) -> S3Settings:
    endpoint = flat["endpoint"].strip()
    if endpoint and not endpoint.startswith(("http://", "https://")):
        raise ConfigError(f"storage.endpoint must be an http:// or https:// URL, got {endpoint!r}")
    # An empty endpoint or region: the environment's (AWS_ENDPOINT_URL, AWS_REGION), else Amazon S3's.
    return settings_with_environment(endpoint, flat["region"].strip(), bool(flat["path_style"]))
