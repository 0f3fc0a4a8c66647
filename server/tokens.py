"""Named access tokens with roles, kept as SHA-256 hashes in the database.

Roles rise: `viewer` reads everything and watches telemetry, `operator` also commands the vehicle
and edits missions and gains, `admin` also deletes flights and manages tokens. The configured
token (AIRSHIP_GS_TOKEN, or the generated token file) is the admin's, named "admin"."""

from __future__ import annotations

import hashlib
import hmac
import re
import secrets
from dataclasses import dataclass

import sqlalchemy as sa
from sqlalchemy.orm import Session as DBSession

from server.db.models import AccessToken

ROLES = ("viewer", "operator", "admin")
ADMIN_NAME = "admin"  # the configured token's name; no stored token may take it
NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9._@-]{0,63}")


class TokenError(ValueError):
    """A request the token store refuses (bad name or role, a name taken, an unknown name)."""


@dataclass(frozen=True)
class Identity:
    """Who a request comes from: the token's name and role."""

    name: str
    role: str

    def may(self, role: str) -> bool:
        """Whether this role includes `role`."""
        return ROLES.index(self.role) >= ROLES.index(role)


def hash_token(token: str) -> str:
    return hashlib.sha256(token.encode()).hexdigest()


def check_name(name: str) -> str:
    if not NAME_RE.fullmatch(name):
        raise TokenError(f"name {name!r}: 1 to 64 letters, digits or . _ @ -, starting with a letter or digit")
    if name == ADMIN_NAME:
        raise TokenError(f"name {name!r} is the configured token's (AIRSHIP_GS_TOKEN or the token file)")
    return name


def check_role(role: str) -> str:
    if role not in ROLES:
        raise TokenError(f"role {role!r}: one of {', '.join(ROLES)}")
    return role


def create_token(db: DBSession, name: str, role: str) -> str:
    """Store a new token for `name` with `role`; returns the token (the only time it is seen)."""
    check_name(name)
    check_role(role)
    if db.scalar(sa.select(AccessToken.id).where(AccessToken.name == name)) is not None:
        raise TokenError(f"name {name!r} already has a token (revoke it first)")
    token = secrets.token_urlsafe(32)
    db.add(AccessToken(name=name, role=role, token_hash=hash_token(token)))
    db.commit()
    return token


def list_tokens(db: DBSession) -> list[AccessToken]:
    return list(db.scalars(sa.select(AccessToken).order_by(AccessToken.name)))


def revoke_token(db: DBSession, name: str) -> None:
    """Delete `name`'s token: it stops working at the next request."""
    row = db.scalar(sa.select(AccessToken).where(AccessToken.name == name))
    if row is None:
        raise TokenError(f"no token named {name!r}")
    db.delete(row)
    db.commit()


def identify(db: DBSession, admin_token: str, given: str | None) -> Identity | None:
    """The identity of a presented token (compared in constant time), or None."""
    if not given:
        return None
    if admin_token and hmac.compare_digest(admin_token.encode(), given.encode()):
        return Identity(ADMIN_NAME, "admin")
    digest = hash_token(given)
    row = db.scalar(sa.select(AccessToken).where(AccessToken.token_hash == digest))
    if row is None or not hmac.compare_digest(row.token_hash, digest):
        return None
    return Identity(row.name, row.role)
