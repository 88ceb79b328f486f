"""Download an official weight file with a progress bar and a sha256 check.

The bytes go to a temporary file beside the target and are renamed into place only once
complete and verified, so an interrupted or corrupt download never leaves a file under the
final name. The check is against the published digest where there is one, else against the
weights lock (rarbot.weights.lock), in which the first download records its digest."""

from __future__ import annotations

import hashlib
import os
import urllib.request
from pathlib import Path

from tqdm import tqdm

from rarbot.weights.registry import WeightsError, get_weights_file, local_path

_CHUNK = 1 << 16


def download(
    url: str,
    dest: str | Path,
    sha256: str | None = None,
    sha256_prefix: str | None = None,
    progress: bool = True,
    timeout: float = 60.0,
    sha256_origin: str = "published",
) -> str:
    """Downloads `url` to `dest`; returns the file's sha256. Raises WeightsError on a short read,
    an HTML page where a binary was expected, or a digest that differs from `sha256`/`sha256_prefix`
    (`sha256_origin` says in the message where the expected digest comes from)."""
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = dest.with_name(f".{dest.name}.part-{os.getpid()}")
    h = hashlib.sha256()
    try:
        with urllib.request.urlopen(url, timeout=timeout) as resp, open(tmp, "wb") as out:
            ctype = resp.headers.get("Content-Type", "")
            if ctype.startswith("text/html"):
                raise WeightsError(
                    f"{url} answered with an HTML page, not the weight file "
                    f"(a login or confirmation page?); download it by hand to {dest}"
                )
            total = int(resp.headers.get("Content-Length") or 0) or None
            got = 0
            with tqdm(
                total=total,
                unit="B",
                unit_scale=True,
                unit_divisor=1024,
                desc=dest.name,
                disable=not progress,
            ) as bar:
                while True:
                    block = resp.read(_CHUNK)
                    if not block:
                        break
                    out.write(block)
                    h.update(block)
                    got += len(block)
                    bar.update(len(block))
            if total is not None and got != total:
                raise WeightsError(f"download of {url} interrupted: got {got} of {total} bytes")
            out.flush()
            os.fsync(out.fileno())
        digest = h.hexdigest()
        if sha256 is not None and digest != sha256.lower():
            raise WeightsError(
                f"sha256 mismatch for {url}: expected {sha256} ({sha256_origin}), got {digest}; "
                "the file was not kept"
            )
        if sha256_prefix is not None and not digest.startswith(sha256_prefix.lower()):
            raise WeightsError(
                f"sha256 mismatch for {url}: expected a digest starting "
                f"{sha256_prefix} (published), got {digest}; the file was not kept"
            )
        os.replace(tmp, dest)
        return digest
    except BaseException as exc:  # KeyboardInterrupt included: never leave a partial file
        tmp.unlink(missing_ok=True)
        if isinstance(exc, OSError) and not isinstance(exc, WeightsError):
            raise WeightsError(f"download of {url} failed: {exc}") from exc
        raise


def fetch(
    name: str,
    force: bool = False,
    progress: bool = True,
    url: str | None = None,
    relock: bool = False,
) -> Path:
    """Fetches the official file `name` into the weights directory and checks it (lock.verify).

    A present file is verified, not downloaded again, unless `force`. `url` overrides the
    registry's (a mirror). A file without a full published digest has its digest recorded in
    the weights lock by its first download; a later download must match it unless `relock`,
    which also accepts a file already on disk (put there by hand) as the new one."""
    from rarbot.weights import lock

    w = get_weights_file(name)
    dest = local_path(name)
    if dest.is_file() and not force:
        if relock:
            digest = lock.relock(name)
            print(f"{name}: accepted {dest} (sha256 {digest}) in {lock.lock_path()}")
        else:
            digest = lock.verify(name, dest)
            print(f"{name}: already present at {dest}, sha256 {digest} ({lock.check_kind(w)} ok)")
        return dest
    expected, origin = w.sha256, "published"
    entry = lock.locked_entry(w) if lock.is_locked(w) and not relock else None
    if entry is not None:
        expected = entry.sha256
        origin = (
            f"recorded in {lock.lock_path()} on {entry.recorded_at}; if the file changed "
            f"upstream on purpose, accept it with `rarbot weights fetch {name} --force --relock`"
        )
    digest = download(
        url or w.url,
        dest,
        sha256=expected,
        sha256_prefix=w.sha256_prefix,
        progress=progress,
        sha256_origin=origin,
    )
    if entry is not None:
        print(f"{name}: sha256 {digest} matches {lock.lock_path()}")
    elif lock.is_locked(w):
        lock.record(name, digest, url or w.url)
        print(f"{name}: no full published sha256; recorded {digest} in {lock.lock_path()}")
    print(f"{name}: saved {dest}")
    return dest
