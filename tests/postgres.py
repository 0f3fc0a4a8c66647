"""A throwaway PostgreSQL cluster for the tests: Debian's server binaries, `initdb` in a temporary
folder, `pg_ctl` start on a Unix socket in that folder (no TCP port), one fresh database per caller
(CREATE DATABASE), stopped (`pg_ctl stop -m fast`) and removed at the end, even on failure.

PostgreSQL refuses to run as root: as root (CI), the cluster runs as Debian's `postgres` system
user (`runuser -u postgres`), in a folder that user owns. `make test` installs the binaries
(`make postgres`); without them the tests fail saying so, they are not skipped.
"""

from __future__ import annotations

import glob
import itertools
import os
import pwd
import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import psycopg

SERVER_BINARIES = "/usr/lib/postgresql/*/bin"
FOLDER_PREFIX = "airship-gs-pg-"
SUPERUSER = "postgres"  # the cluster's superuser (initdb -U), whoever runs it
MISSING = ("PostgreSQL's server binaries (initdb, pg_ctl) are not installed under " + SERVER_BINARIES
           + ": `make postgres` (apt-get install postgresql) installs them")


def server_bin() -> Path:
    """The newest installed PostgreSQL's bin folder; RuntimeError naming the fix when there is none."""
    found = sorted(glob.glob(f"{SERVER_BINARIES}/initdb"), key=lambda p: int(Path(p).parts[-3]))
    if not found:
        raise RuntimeError(MISSING)
    return Path(found[-1]).parent


class Cluster:
    """A running cluster reached through the Unix socket in `folder`."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self._names = itertools.count(1)

    def url(self, database: str = "postgres") -> str:
        """The SQLAlchemy URL of `database` on this cluster."""
        return f"postgresql+psycopg://{SUPERUSER}@/{database}?host={self.folder}"

    def connect(self, database: str = "postgres") -> psycopg.Connection:
        return psycopg.connect(host=str(self.folder), user=SUPERUSER, dbname=database, autocommit=True)

    def new_database(self, prefix: str = "gs") -> str:
        """A fresh, empty database; returns its SQLAlchemy URL."""
        name = f"{prefix}_{next(self._names)}"
        with self.connect() as conn:
            conn.execute(f'CREATE DATABASE "{name}"')
        return self.url(name)


def _runner() -> tuple[list[str], int | None]:
    """The command prefix that runs the server binaries, and the uid that must own the folder
    (None: ourselves). As root, Debian's `postgres` user."""
    if os.geteuid() != 0:
        return [], None
    try:
        user = pwd.getpwnam("postgres")
    except KeyError:
        raise RuntimeError("running as root, and there is no `postgres` user to run PostgreSQL as: "
                           "`apt-get install postgresql` creates it") from None
    return ["runuser", "-u", user.pw_name, "--"], user.pw_uid


@contextmanager
def running_cluster() -> Iterator[Cluster]:
    """Start a throwaway cluster; stop and remove it on the way out (and those of earlier runs
    that were killed before they could)."""
    bin_dir = server_bin()
    prefix, uid = _runner()
    _remove_orphans(bin_dir, prefix)
    folder = Path(tempfile.mkdtemp(prefix=FOLDER_PREFIX))
    data = folder / "data"
    (folder / "owner.pid").write_text(str(os.getpid()))
    if uid is not None:
        os.chown(folder, uid, -1)
    try:
        _run([*prefix, str(bin_dir / "initdb"), "-D", str(data), "-U", SUPERUSER, "--auth=trust",
              "--encoding=UTF8", "--locale=C.UTF-8", "--no-sync"])
        options = (f"-c listen_addresses='' -c unix_socket_directories='{folder}' -c fsync=off "
                   "-c full_page_writes=off -c synchronous_commit=off -c max_connections=200")
        _run([*prefix, str(bin_dir / "pg_ctl"), "start", "-w", "-t", "60", "-D", str(data),
              "-l", str(folder / "server.log"), "-o", options])
        yield Cluster(folder)
    finally:
        if (data / "postmaster.pid").exists():  # started, or still starting after a failed wait
            _run([*prefix, str(bin_dir / "pg_ctl"), "stop", "-w", "-m", "fast", "-D", str(data)])
        shutil.rmtree(folder, ignore_errors=True)


def _remove_orphans(bin_dir: Path, prefix: list[str]) -> None:
    """Stop and remove the clusters whose test run died (kill -9) without stopping them."""
    for owner in Path(tempfile.gettempdir()).glob(f"{FOLDER_PREFIX}*/owner.pid"):
        try:
            os.kill(int(owner.read_text()), 0)
            continue  # its run goes on
        except ProcessLookupError:
            pass
        except (ValueError, PermissionError):
            continue
        data = owner.parent / "data"
        if (data / "postmaster.pid").exists():
            subprocess.run([*prefix, str(bin_dir / "pg_ctl"), "stop", "-w", "-m", "immediate", "-D", str(data)],
                           capture_output=True)
        shutil.rmtree(owner.parent, ignore_errors=True)


def _run(command: list[str]) -> None:
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed ({done.returncode}): {done.stderr.strip()[-2000:]}")
