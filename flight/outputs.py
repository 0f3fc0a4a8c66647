"""Output files written all or none, and the bad input that stops a command before it writes."""

from __future__ import annotations

import errno
import os
import signal
import stat
import tempfile
from pathlib import Path


class UsageError(Exception):
    """Bad input: the CLI prints the message as one line and exits with status 2."""


class Outputs:
    """Output files, written all or none. Each is reserved before the flight, so that a path
    that cannot be written is bad input (UsageError) before anything flies: a regular file (or
    the file a symlink points to) as a temporary beside it, which `commit` moves into place
    together with the others, and the end of the `with` block deletes if it was not; a device
    or a FIFO (/dev/null, a pipe) is written directly. New files get the mode open() gives
    them (0666 less the umask), a replaced one keeps its mode."""

    def __init__(self, *paths: Path | None) -> None:
        self._files: dict[Path, tuple[Path, Path | None]] = {}  # path -> (target, temporary)
        try:
            for path in paths:
                if path is not None:
                    self._reserve(path)
        except BaseException:
            self._discard()
            raise

    def _reserve(self, path: Path) -> None:
        try:
            mode = os.stat(path).st_mode  # through symlinks
        except FileNotFoundError:
            mode = None
        except OSError as exc:
            raise UsageError(f"{path}: {exc.strerror}") from None
        if mode is not None and stat.S_ISDIR(mode):
            raise UsageError(f"{path}: is a folder")
        if mode is not None and not os.access(path, os.W_OK):
            raise UsageError(f"{path}: {os.strerror(errno.EACCES)}")
        special = mode is not None and not stat.S_ISREG(mode)  # a device or a FIFO: written in place
        target = path if special else Path(os.path.realpath(path))
        if any(target == other for other, _ in self._files.values()):
            raise UsageError(f"{path}: given for two outputs")
        self._files[path] = (target, None if special else self._temporary(path, target))

    @staticmethod
    def _temporary(path: Path, target: Path) -> Path:
        if not target.parent.is_dir():
            raise UsageError(f"{path}: the folder does not exist")
        try:
            fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
        except OSError as exc:
            raise UsageError(f"{path}: {exc.strerror}") from None
        os.close(fd)
        return Path(tmp)

    def __getitem__(self, path: Path) -> Path:
        """Where to write the output given as `path`."""
        target, tmp = self._files[path]
        return tmp or target

    def __enter__(self) -> Outputs:
        return self

    def __exit__(self, *_) -> None:
        self._discard()

    def commit(self) -> None:
        """Move every output into place (a Ctrl-C meanwhile is ignored: all of them, not some)."""
        umask = os.umask(0)
        os.umask(umask)
        handler = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            for target, tmp in self._files.values():
                if tmp is not None:
                    try:
                        os.chmod(tmp, stat.S_IMODE(os.stat(target).st_mode))
                    except FileNotFoundError:
                        os.chmod(tmp, 0o666 & ~umask)
                    os.replace(tmp, target)
            self._files.clear()
        finally:
            signal.signal(signal.SIGINT, handler)

    def _discard(self) -> None:
        for _, tmp in self._files.values():
            if tmp is not None:
                tmp.unlink(missing_ok=True)
