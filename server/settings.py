"""Server settings: command-line flags and `AIRSHIP_GS_*` environment variables (pydantic-settings)."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, SecretStr
from pydantic_settings import BaseSettings, SettingsConfigDict

REPO_ROOT = Path(__file__).resolve().parents[1]


class Settings(BaseSettings):
    """Everything the ground-station server can be told; each field is also `AIRSHIP_GS_<NAME>`."""

    model_config = SettingsConfigDict(env_prefix="AIRSHIP_GS_", extra="forbid")

    host: str = "127.0.0.1"
    port: int = Field(8000, ge=0, le=65535)
    data_dir: Path = Path("data")
    db: str | None = Field(None, min_length=1, description="SQLAlchemy URL; default an SQLite file in data_dir")
    source: str = Field("sim", description="vehicle source started by `serve`: sim (idle until POST /api/session)")
    guidance: Literal["vehicle", "ground"] = Field(
        "vehicle", description="with source mavlink:URL: who flies mode waypoint (ground: this station's "
                               "guidance by setpoints, for a vehicle without its own)")
    token: SecretStr | None = Field(None, description="operator token; generated and stored in data_dir when unset")
    cors_origins: list[str] = Field(default_factory=list, description="extra browser origins besides our own")
    web_dir: Path = REPO_ROOT / "web"
    # geodetic origin (the GPS base antenna) for lat/lon <-> local NED; a .plan's home is used when unset
    origin_lat_deg: float | None = Field(None, ge=-90, le=90)
    origin_lon_deg: float | None = Field(None, ge=-180, le=180)
    origin_alt_m: float = 0.0
    max_upload_bytes: int = Field(5_000_000, gt=0, description="larger request bodies get 413")
    commit_interval_s: float = Field(0.5, gt=0, le=1.0, description="samples are committed at least this often")
    ws_queue_len: int = Field(256, ge=8, description="per-client WebSocket backlog (oldest dropped when full)")
    ws_lag_limit_s: float = Field(3.0, gt=0, description="a client dropping samples this long is disconnected")
    max_sessions: int = Field(1, ge=1)

    def database_url(self) -> str:
        return self.db or f"sqlite:///{(self.data_dir / 'airship-gs.sqlite3').as_posix()}"

    def own_origin(self, port: int | None = None) -> str:
        return f"http://{self.host}:{self.port if port is None else port}"

    def origin(self) -> tuple[float, float, float] | None:
        """The configured geodetic origin (lat deg, lon deg, alt m), or None."""
        if self.origin_lat_deg is None or self.origin_lon_deg is None:
            return None
        return (self.origin_lat_deg, self.origin_lon_deg, self.origin_alt_m)


def command_settings(db: str | None) -> tuple[Settings, str]:
    """The settings of a command line tool with `--db` (None: the settings' own database) and its
    database URL, checked; ValueError naming what is wrong."""
    from server.db.engine import url_problem

    if db is not None and not db.strip():
        raise ValueError("--db: must not be empty (leave it out for the data folder's SQLite file)")
    settings = Settings(**({"db": db} if db else {}))
    url = settings.database_url()
    if problem := url_problem(url):
        raise ValueError(problem)
    return settings, url
