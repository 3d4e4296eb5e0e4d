"""Where the library and the results live: local folders, ``file://`` URIs and S3, mapped in one place.

A folder is given as one URI. A local path or ``file://`` URI stays a :class:`pathlib.Path`; an
object-store URI (``s3a://bucket/prefix`` or ``s3://bucket/prefix``) becomes the canonical string
``s3a://bucket/prefix``. Each engine then gets the form it takes:

* Spark (the tables, the executors' feature reads): ``s3a://bucket/prefix/table`` through Hadoop's
  S3A connector (``hadoop-aws`` from Maven, :func:`spark_settings`);
* delta-rs (the driver's bookkeeping, every reader): ``s3://bucket/prefix/table`` with storage
  options (:func:`delta_location`);
* the lease, the format marker and the current answer: the S3 API through boto3
  (:mod:`jobs.runtime.s3`), with conditional writes.

Where the S3 API answers (endpoint, region, path-style access) is the ``[storage]`` config
section, installed for the process with :func:`use_settings`. Credentials always come from the
standard AWS chain.
"""
from __future__ import annotations

import os
from pathlib import Path
from urllib.parse import unquote, urlparse

from jobs.runtime.s3 import S3Settings, credentials

OBJECT_SCHEMES = ("s3a", "s3")
# Hadoop's S3A connector at the version of the Hadoop client that pyspark ships; it brings the
# matching AWS SDK bundle.
HADOOP_AWS_PACKAGE = "org.apache.hadoop:hadoop-aws:3.4.2"

_settings = {"current": None}


def use_settings(settings: S3Settings | None) -> None:
    """Install the process's S3 settings (the ``[storage]`` section); None: from the environment.

    Parameters
    ----------
    settings : S3Settings or None

    Returns
    -------
    None
    """
    _settings["current"] = settings


def current_settings() -> S3Settings:
    """The process's S3 settings: those installed by :func:`use_settings`, else the environment's.

    Returns
    -------
    S3Settings
        Without installed settings: ``AWS_ENDPOINT_URL`` and ``AWS_REGION`` of the environment,
        path-style access when an endpoint is given.
    """
    installed = _settings["current"]
    return installed if installed is not None else settings_with_environment()


def settings_with_environment(endpoint: str | None = None, region: str | None = None,
                              path_style: bool | None = None) -> S3Settings:
    """S3 settings whose empty values come from the environment, as the AWS tools read it.

    Parameters
    ----------
    endpoint, region : str, optional
        Given values; empty or None: ``AWS_ENDPOINT_URL_S3`` / ``AWS_ENDPOINT_URL`` and
        ``AWS_REGION`` / ``AWS_DEFAULT_REGION`` (None where those are unset too).
    path_style : bool, optional
        None: path-style exactly when there is an endpoint.

    Returns
    -------
    S3Settings
        The endpoint without a trailing slash.
    """
    endpoint = endpoint or os.environ.get("AWS_ENDPOINT_URL_S3") or os.environ.get("AWS_ENDPOINT_URL") or None
    region = region or os.environ.get("AWS_REGION") or os.environ.get("AWS_DEFAULT_REGION") or None
    endpoint = endpoint.rstrip("/") if endpoint else None
    return S3Settings(endpoint, region, endpoint is not None if path_style is None else bool(path_style))


def is_object_store(location) -> bool:
    """True for an ``s3a://`` or ``s3://`` folder.

    Parameters
    ----------
    location : str or Path

    Returns
    -------
    bool
    """
    return isinstance(location, str) and urlparse(location).scheme in OBJECT_SCHEMES


def parse_folder(location) -> Path | str:
    """A folder given as a path or URI, in the form the rest of the product takes.

    Parameters
    ----------
    location : str or Path
        ``/data/wtsj``, ``relative/dir``, ``file:///data/wtsj``, ``file://localhost/data/wtsj``,
        ``s3a://bucket/prefix`` or ``s3://bucket/prefix``.

    Returns
    -------
    pathlib.Path or str
        A Path for a local folder; ``"s3a://bucket/prefix"`` (no trailing slash) for S3.

    Raises
    ------
    ValueError
        For another scheme (``hdfs://``, ...), a ``file://`` URI naming another host, or an S3 URI
        without a bucket.
    """
    text = str(location)
    if "://" not in text and not text.startswith("file:"):
        return Path(text)
    parsed = urlparse(text)
    if parsed.scheme in OBJECT_SCHEMES:
        if not parsed.netloc:
            raise ValueError(f"{text}: an S3 folder names its bucket: s3a://bucket/prefix")
        prefix = unquote(parsed.path).strip("/")
        return f"s3a://{parsed.netloc}/{prefix}" if prefix else f"s3a://{parsed.netloc}"
    if parsed.scheme != "file":
        raise ValueError(f"{text}: the folder must be a local path, a file:// URI (a shared mount is fine) or "
                         f"an S3 URI (s3a://bucket/prefix); {parsed.scheme}:// is not supported")
    if parsed.netloc not in ("", "localhost"):
        raise ValueError(f"{text}: a file:// URI must name this machine (file:///path), not {parsed.netloc!r}")
    return Path(unquote(parsed.path))


def local_folder(location) -> Path:
    """The local path of a folder given as a path or a ``file://`` URI.

    Parameters
    ----------
    location : str or Path

    Returns
    -------
    pathlib.Path

    Raises
    ------
    ValueError
        For an S3 folder (the caller needs a local one) or a scheme :func:`parse_folder` refuses.
    """
    folder = parse_folder(location)
    if isinstance(folder, str):
        raise ValueError(f"{folder}: this needs a local folder, not an object store")
    return folder


def bucket_and_key(location, *names: str) -> tuple[str, str]:
    """The bucket and the key of ``location/names...`` on S3.

    Parameters
    ----------
    location : str
        An S3 folder.
    *names : str
        Path parts below it.

    Returns
    -------
    (str, str)
        The key has no leading slash and, for a folder, no trailing one.
    """
    parsed = urlparse(str(parse_folder(location)))
    parts = [parsed.path.strip("/"), *(n.strip("/") for n in names)]
    return parsed.netloc, "/".join(p for p in parts if p)


def listing_prefix(location, *names: str) -> tuple[str, str]:
    """The bucket, and the key prefix that lists everything under ``location/names...`` on S3.

    Parameters
    ----------
    location : str
        An S3 folder.
    *names : str
        Path parts below it.

    Returns
    -------
    (str, str)
        The prefix ends in ``/``, or is empty for a bucket's root.
    """
    bucket, key = bucket_and_key(location, *names)
    return bucket, f"{key}/" if key else ""


def child(location, *names: str) -> Path | str:
    """``location/names...`` as a Path (local) or an ``s3a://`` URI.

    Parameters
    ----------
    location : str or Path
    *names : str

    Returns
    -------
    pathlib.Path or str
    """
    folder = parse_folder(location)
    if isinstance(folder, Path):
        return folder.joinpath(*names)
    bucket, key = bucket_and_key(folder, *names)
    return f"s3a://{bucket}/{key}"


def absolute(location) -> Path | str:
    """``location`` with a local path made absolute (S3 URIs as they are)."""
    folder = parse_folder(location)
    return folder.absolute() if isinstance(folder, Path) else folder


def table_location(out, name: str) -> str:
    """The location of table ``name`` under the results folder, as Spark takes it.

    Parameters
    ----------
    out : str or Path
        The results folder.
    name : str
        Table name.

    Returns
    -------
    str
        An absolute local path, or ``s3a://bucket/prefix/name``.
    """
    return str(absolute(child(out, name)))


def delta_location(out, name: str) -> tuple[str, dict | None]:
    """The location of table ``name`` as delta-rs takes it, with its storage options.

    Parameters
    ----------
    out : str or Path
        The results folder.
    name : str
        Table name.

    Returns
    -------
    (str, dict or None)
        An absolute local path and None; or ``s3://bucket/prefix/name`` and the options: the
        endpoint, region and addressing of :func:`current_settings`, conditional put by ETag (how
        delta-rs commits safely on S3) and the chain's credentials, in memory only.
    """
    folder = parse_folder(out)
    if isinstance(folder, Path):
        return str((folder / name).absolute()), None
    bucket, key = bucket_and_key(folder, name)
    return f"s3://{bucket}/{key}", delta_storage_options(current_settings())


def delta_storage_options(settings: S3Settings) -> dict:
    """delta-rs storage options for ``settings`` (credentials from the standard chain).

    Parameters
    ----------
    settings : S3Settings

    Returns
    -------
    dict
    """
    import boto3

    options = {"conditional_put": "etag", **credentials()}
    options["AWS_REGION"] = settings.region or boto3.session.Session().region_name or "us-east-1"
    if settings.endpoint:
        options["AWS_ENDPOINT_URL"] = settings.endpoint
        if settings.endpoint.startswith("http://"):
            options["AWS_ALLOW_HTTP"] = "true"
    if settings.path_style:
        options["AWS_VIRTUAL_HOSTED_STYLE_REQUEST"] = "false"
    return options


def spark_settings(settings: S3Settings) -> dict:
    """Spark settings of the S3A connector for ``settings``: Hadoop's ``fs.s3a.*`` keys.

    Parameters
    ----------
    settings : S3Settings

    Returns
    -------
    dict
        Credentials from the AWS SDK's default chain (environment, system properties, web
        identity, profile, container and instance roles). ``spark.jars.packages`` is left to
        :func:`jobs.runtime.session.build_session` (it adds :data:`HADOOP_AWS_PACKAGE`).
    """
    conf = {
        "spark.hadoop.fs.s3a.aws.credentials.provider":
            "software.amazon.awssdk.auth.credentials.DefaultCredentialsProvider",
        "spark.hadoop.fs.s3a.path.style.access": str(bool(settings.path_style)).lower(),
    }
    if settings.endpoint:
        conf["spark.hadoop.fs.s3a.endpoint"] = settings.endpoint
        conf["spark.hadoop.fs.s3a.connection.ssl.enabled"] = str(settings.endpoint.startswith("https://")).lower()
    if settings.region:
        conf["spark.hadoop.fs.s3a.endpoint.region"] = settings.region
    elif settings.endpoint:
        conf["spark.hadoop.fs.s3a.endpoint.region"] = "us-east-1"  # a custom server ignores it; S3A needs one
    return conf


def folder_argument(text: str) -> Path | str:
    """``argparse`` type of ``--out`` and ``--library``: :func:`parse_folder`, errors as usage errors."""
    import argparse

    try:
        return parse_folder(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
