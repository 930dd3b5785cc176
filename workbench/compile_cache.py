"""A cache of compiled libraries that never loads a file it did not verify.

One job: give :mod:`workbench.codegen` the path of a shared library for a key,
building it on first use, such that

* the library is compiled inside the cache folder under a temporary name and
  moved into place with ``os.replace`` (atomic on one filesystem: a process
  that has the old file loaded keeps its inode; nothing rewrites a loaded
  library, whatever filesystem the temporary folder is on);
* one process compiles a key at a time (an ``flock`` per key); the others
  wait and then use its result;
* a SHA-256 of the library is recorded when it is built and checked before
  every load; a mismatch (a truncated, corrupted or replaced file) deletes
  the entry and rebuilds it;
* the folder is created private (0700) and refused if another user owns it
  or others may write into it: then a private temporary cache is used, with
  a :class:`CacheWarning` (a library planted in a shared folder would run its
  constructor in this process);
* the key holds the platform, the compiler (its resolved path and its
  version line), the flags, CasADi's version and the function itself.

``$WORKBENCH_CACHE`` names the folder (default ``~/.cache/drivetrain-workbench``).
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import platform
import shutil
import stat
import subprocess
import tempfile
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from functools import cache
from pathlib import Path

from workbench.errors import InputError

ENV_VAR = "WORKBENCH_CACHE"


class CacheWarning(UserWarning):
    """The cache folder could not be used as it is (not private, not writable); a private temporary one is."""


def default_root() -> Path:
    root = os.environ.get(ENV_VAR) or os.path.join(os.path.expanduser("~"), ".cache", "drivetrain-workbench")
    return Path(root)


@cache
def _private_fallback() -> Path:
    return Path(tempfile.mkdtemp(prefix="workbench-cache-"))  # mkdtemp creates it 0700


def private_folder(root: Path | None = None) -> Path:
    """The cache folder, created 0700; a private temporary folder (with a warning) if it is not safe to use."""
    path = Path(root) if root is not None else default_root()
    try:
        path.mkdir(mode=0o700, parents=True, exist_ok=True)
        st = path.stat()
    except OSError as err:
        return _fallback(path, f"cannot be created ({err.strerror})")
    if st.st_uid != os.getuid():
        return _fallback(path, f"belongs to another user (uid {st.st_uid})")
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        return _fallback(path, f"may be written by others (mode {stat.S_IMODE(st.st_mode):o})")
    if not os.access(path, os.W_OK | os.X_OK):
        return _fallback(path, "is not writable")
    return path


def _fallback(path: Path, why: str) -> Path:
    tmp = _private_fallback()
    warnings.warn(
        f"compile cache {path} {why}; using the private temporary cache {tmp} for this process "
        f"(set ${ENV_VAR} to a private folder of your own)",
        CacheWarning,
        stacklevel=3,
    )
    return tmp


@cache
def compiler_identity(compiler: str) -> str:
    """The compiler's resolved path and the first line of its ``--version`` (part of the cache key)."""
    path = shutil.which(compiler) or compiler
    try:
        proc = subprocess.run([path, "--version"], capture_output=True, text=True, timeout=30)
        version = (proc.stdout or proc.stderr).splitlines()[0] if (proc.stdout or proc.stderr) else ""
    except (OSError, subprocess.SubprocessError):
        version = ""
    return f"{os.path.realpath(path)} {version}"


def cache_key(*parts: str) -> str:
    """SHA-256 (first 24 hex digits) of the parts and the platform."""
    h = hashlib.sha256()
    for p in (platform.system(), platform.machine(), platform.python_implementation(), *parts):
        h.update(p.encode())
        h.update(b"\0")
    return h.hexdigest()[:24]


def file_digest(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


@contextmanager
def key_lock(folder: Path, stem: str) -> Iterator[None]:
    """An exclusive lock for one key (held while checking or building it)."""
    fd = os.open(folder / f"{stem}.lock", os.O_CREAT | os.O_RDWR, 0o600)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)


class CompileCache:
    """Verified shared libraries by key in one private folder (module docstring).

    ``library(stem, build)`` returns the path of ``<stem>.so``, calling
    ``build(tmp_so, work_dir)`` to make it when it is missing or fails its
    check. ``last_origin`` says what the last call did: ``"built"``,
    ``"loaded"`` or ``"rebuilt"`` (an entry failed its check).
    """

    def __init__(self, root: Path | None = None):
        self.folder = private_folder(root)
        self.last_origin = ""

    def paths(self, stem: str) -> tuple[Path, Path]:
        return self.folder / f"{stem}.so", self.folder / f"{stem}.sha256"

    def verified(self, stem: str) -> bool:
        so, digest = self.paths(stem)
        try:
            return so.is_file() and digest.read_text().strip() == file_digest(so)
        except OSError:
            return False

    def discard(self, stem: str) -> None:
        for p in self.paths(stem):
            p.unlink(missing_ok=True)

    def library(self, stem: str, build: Callable[[Path, Path], None]) -> Path:
        so, digest = self.paths(stem)
        with key_lock(self.folder, stem):
            if self.verified(stem):
                self.last_origin = "loaded"
                return so
            self.last_origin = "rebuilt" if so.exists() or digest.exists() else "built"
            self.discard(stem)
            with tempfile.TemporaryDirectory(dir=self.folder, prefix=f".{stem}.") as work:
                tmp_so = Path(work) / so.name
                build(tmp_so, Path(work))
                value = file_digest(tmp_so)
                tmp_digest = Path(work) / digest.name
                tmp_digest.write_text(value + "\n")
                os.replace(tmp_so, so)  # same filesystem: atomic, new inode
                os.replace(tmp_digest, digest)
        return so


def resolve_compiler() -> str | None:
    """The C compiler: ``$CC`` (an error if it names nothing that runs), else ``cc`` or ``gcc``; None if none."""
    cc = os.environ.get("CC")
    if cc:
        found = shutil.which(cc)
        if not found:
            raise InputError("CC", f"the compiler named by $CC ({cc!r}) is not found; unset CC or name a C compiler")
        return found
    return shutil.which("cc") or shutil.which("gcc")
