"""Objects on the S3 API: the client, small reads and writes, conditional writes, listings.

The lease, the format marker, the current answer's pointer and libraries on S3 use this module;
the tables go through Spark's ``s3a`` connector and delta-rs instead (:mod:`jobs.runtime.storage`).
Credentials come from the standard AWS chain (environment, profile, instance role), never from
the results folder or the configuration. Conditional writes (``If-None-Match: *``, ``If-Match``)
are what Amazon S3, MinIO, GCS's XML API and Cloudflare R2 offer.
"""
from __future__ import annotations

import threading
from dataclasses import dataclass
from datetime import datetime
from typing import NamedTuple


@dataclass(frozen=True)
class S3Settings:
    """Where the S3 API answers (the ``[storage]`` config section).

    Attributes
    ----------
    endpoint : str or None
        ``http(s)://host:port`` of an S3-compatible server; None for Amazon S3 (or the
        ``AWS_ENDPOINT_URL`` of the environment).
    region : str or None
        Region; None for the chain's (``AWS_REGION``, the profile), else ``us-east-1``.
    path_style : bool
        Address buckets as ``endpoint/bucket/key`` (MinIO, most servers) instead of
        ``bucket.endpoint/key``.
    """

    endpoint: str | None = None
    region: str | None = None
    path_style: bool = False


class ObjectInfo(NamedTuple):
    """One object of a listing or a HEAD: its key, size, ETag and last change (the server's clock)."""

    key: str
    size: int
    etag: str
    last_modified: datetime


class StoreError(OSError):
    """An S3 request failed for a reason other than a failed precondition (one line)."""


_clients: dict = {}
_lock = threading.Lock()


def client(settings: S3Settings):
    """A boto3 S3 client for ``settings``, one per process and settings (boto3 clients are thread-safe).

    Parameters
    ----------
    settings : S3Settings

    Returns
    -------
    botocore.client.S3
    """
    with _lock:
        made = _clients.get(settings)
        if made is None:
            import boto3
            from botocore.config import Config

            session = boto3.session.Session()
            region = settings.region or session.region_name or "us-east-1"
            made = session.client(
                "s3", endpoint_url=settings.endpoint or None, region_name=region,
                config=Config(s3={"addressing_style": "path" if settings.path_style else "auto"},
                              retries={"max_attempts": 5, "mode": "standard"}))
            _clients[settings] = made
        return made


def credentials() -> dict:
    """The standard chain's credentials as ``AWS_*`` storage options (empty if the chain has none).

    Returns
    -------
    dict
        ``AWS_ACCESS_KEY_ID``, ``AWS_SECRET_ACCESS_KEY`` and ``AWS_SESSION_TOKEN`` when set. They are
        passed to delta-rs in memory only.
    """
    import boto3

    found = boto3.session.Session().get_credentials()
    if found is None:
        return {}
    frozen = found.get_frozen_credentials()
    options = {"AWS_ACCESS_KEY_ID": frozen.access_key, "AWS_SECRET_ACCESS_KEY": frozen.secret_key}
    if frozen.token:
        options["AWS_SESSION_TOKEN"] = frozen.token
    return options


def _code(exc) -> str:
    return str(getattr(exc, "response", {}).get("Error", {}).get("Code", ""))


def _status(exc) -> int:
    return int(getattr(exc, "response", {}).get("ResponseMetadata", {}).get("HTTPStatusCode", 0) or 0)


def _failed(action: str, bucket: str, key: str, exc) -> StoreError:
    return StoreError(f"S3 {action} of s3://{bucket}/{key} failed: {_code(exc) or type(exc).__name__} "
                      f"({str(exc).splitlines()[0][:200]})")


def get(settings: S3Settings, bucket: str, key: str) -> tuple[bytes, str] | None:
    """Read one object.

    Returns
    -------
    (bytes, str) or None
        Its content and ETag; None if there is no such object.
    """
    found = get_object(settings, bucket, key)
    return None if found is None else (found[0], found[1].etag)


def get_object(settings: S3Settings, bucket: str, key: str) -> tuple[bytes, ObjectInfo] | None:
    """Read one object with what the answer says of it (one GET, no HEAD).

    Returns
    -------
    (bytes, ObjectInfo) or None
        Its content, and its key, size, ETag and ``Last-Modified``; None if there is no such object.
    """
    from botocore.exceptions import BotoCoreError, ClientError

    try:
        answer = client(settings).get_object(Bucket=bucket, Key=key)
        data = answer["Body"].read()
    except ClientError as exc:
        if _code(exc) in ("NoSuchKey", "404") or _status(exc) == 404:
            return None
        raise _failed("GET", bucket, key, exc) from None
    except BotoCoreError as exc:
        raise _failed("GET", bucket, key, exc) from None
    return data, ObjectInfo(key, len(data), answer["ETag"], answer["LastModified"])


def head(settings: S3Settings, bucket: str, key: str) -> tuple[ObjectInfo, datetime] | None:
    """HEAD one object.

    Returns
    -------
    (ObjectInfo, datetime) or None
        The object, and the server's clock at the answer (its ``Date`` header); None if absent.
    """
    from botocore.exceptions import BotoCoreError, ClientError
    from email.utils import parsedate_to_datetime

    try:
        answer = client(settings).head_object(Bucket=bucket, Key=key)
    except ClientError as exc:
        if _status(exc) == 404 or _code(exc) in ("NoSuchKey", "404", "NotFound"):
            return None
        raise _failed("HEAD", bucket, key, exc) from None
    except BotoCoreError as exc:
        raise _failed("HEAD", bucket, key, exc) from None
    date = answer.get("ResponseMetadata", {}).get("HTTPHeaders", {}).get("date")
    now = parsedate_to_datetime(date) if date else answer["LastModified"]
    return ObjectInfo(key, int(answer["ContentLength"]), answer["ETag"], answer["LastModified"]), now


def put(settings: S3Settings, bucket: str, key: str, data: bytes, *, if_none_match: bool = False,
        if_match: str | None = None) -> str | None:
    """Write one object, optionally only if it does not exist or still has ETag ``if_match``.

    Parameters
    ----------
    settings : S3Settings
    bucket, key : str
    data : bytes
    if_none_match : bool
        Only create: ``If-None-Match: *``.
    if_match : str, optional
        Only replace the object with this ETag: ``If-Match``.

    Returns
    -------
    str or None
        The new ETag; None if the precondition failed (412, or 409 for a concurrent conditional
        write of the same key).
    """
    from botocore.exceptions import BotoCoreError, ClientError

    extra = {}
    if if_none_match:
        extra["IfNoneMatch"] = "*"
    if if_match is not None:
        extra["IfMatch"] = if_match
    try:
        return client(settings).put_object(Bucket=bucket, Key=key, Body=data, **extra)["ETag"]
    except ClientError as exc:
        if extra and (_status(exc) in (409, 412) or _code(exc) in ("PreconditionFailed",
                                                                   "ConditionalRequestConflict")):
            return None
        raise _failed("PUT", bucket, key, exc) from None
    except BotoCoreError as exc:
        raise _failed("PUT", bucket, key, exc) from None


def delete(settings: S3Settings, bucket: str, keys: list[str]) -> None:
    """Delete objects (absent ones are fine), up to 1,000 per request."""
    from botocore.exceptions import BotoCoreError, ClientError

    for start in range(0, len(keys), 1000):
        chunk = keys[start:start + 1000]
        try:
            client(settings).delete_objects(Bucket=bucket, Delete={"Objects": [{"Key": k} for k in chunk],
                                                                    "Quiet": True})
        except (ClientError, BotoCoreError) as exc:
            raise _failed("DELETE", bucket, chunk[0], exc) from None


def list_objects(settings: S3Settings, bucket: str, prefix: str, limit: int | None = None) -> list[ObjectInfo]:
    """List the objects whose keys start with ``prefix`` (recursively), sorted by key.

    Parameters
    ----------
    settings : S3Settings
    bucket, prefix : str
    limit : int, optional
        Stop after this many.

    Returns
    -------
    list of ObjectInfo
    """
    from botocore.exceptions import BotoCoreError, ClientError

    found: list[ObjectInfo] = []
    pages = client(settings).get_paginator("list_objects_v2").paginate(
        Bucket=bucket, Prefix=prefix, PaginationConfig={"PageSize": min(1000, limit or 1000)})
    try:
        for page in pages:
            for item in page.get("Contents", []):
                found.append(ObjectInfo(item["Key"], int(item["Size"]), item["ETag"], item["LastModified"]))
                if limit is not None and len(found) >= limit:
                    return found
    except ClientError as exc:
        if _code(exc) == "NoSuchBucket":
            raise StoreError(f"s3://{bucket}: no such bucket") from None
        raise _failed("LIST", bucket, prefix, exc) from None
    except BotoCoreError as exc:
        raise _failed("LIST", bucket, prefix, exc) from None
    return found
