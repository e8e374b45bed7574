"""API tokens: random secrets shown once, stored as SHA-256 digests, checked per request.

A token has 256 bits of entropy, so a fast hash is enough: there is nothing to brute-force
that a slow password hash would protect.

A sign-in link carries a one-time code, never a token: the dashboard exchanges it (POST
/api/auth/exchange) for a new token of its own, once, within SIGNIN_CODE_TTL; a browser's
history keeps only a spent code.

`Authenticate` checks the token of every /api request but the public ones from its headers
alone, outermost of the API's limits: a request without a valid token is answered 401 before
a byte of its body is read or a place of the in-flight gate is taken (backend/gate.py).
"""

import hashlib
import secrets
from datetime import timedelta
from typing import Annotated

from anyio import to_thread
from fastapi import APIRouter, Depends, HTTPException, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from pydantic import BaseModel, ConfigDict, Field
from sqlalchemy import select, update
from sqlalchemy.exc import OperationalError
from sqlalchemy.exc import TimeoutError as PoolTimeout
from starlette.types import ASGIApp, Receive, Scope, Send

from backend.db import Database
from backend.gate import send_json
from backend.models import ApiToken, SigninCode, utcnow

PREFIX = "mlt_"
PREFIX_LEN = 10  # characters of a token kept in clear to name it in listings
CODE_PREFIX = "mlc_"
SIGNIN_CODE_TTL = timedelta(minutes=15)
bearer = HTTPBearer(auto_error=False, description="a token from `mimiclab token create`")


def hash_token(token: str) -> str:
    return hashlib.sha256(token.encode()).hexdigest()


def create_token(db: Database, name: str) -> str:
    """A new token; only its digest is stored, so this is the one time it can be shown."""
    with db.session() as s:
        return _add_token(s, name)


def _add_token(s, name: str) -> str:
    token = PREFIX + secrets.token_urlsafe(32)
    s.add(ApiToken(name=name, token_hash=hash_token(token), prefix=token[:PREFIX_LEN]))
    return token


def create_signin_code(db: Database, name: str, ttl: timedelta = SIGNIN_CODE_TTL) -> str:
    """A code for a sign-in link: exchanged once within `ttl` for a new token `name`."""
    code = CODE_PREFIX + secrets.token_urlsafe(24)
    with db.session() as s:
        s.add(SigninCode(code_hash=hash_token(code), name=name, expires_at=utcnow() + ttl))
    return code


def exchange_signin_code(db: Database, code: str) -> str | None:
    """The new token for an unused, unexpired code (spending it), else None. One conditional
    UPDATE: of two racing exchanges of a code, one wins."""
    digest, now = hash_token(code), utcnow()
    with db.session() as s:
        spent = s.execute(
            update(SigninCode)
            .where(
                SigninCode.code_hash == digest,
                SigninCode.used_at.is_(None),
                SigninCode.expires_at > now,
            )
            .values(used_at=now)
        ).rowcount
        if not spent:
            return None
        name = s.scalar(select(SigninCode.name).where(SigninCode.code_hash == digest))
        return _add_token(s, name)


signin = APIRouter(tags=["auth"])


class SigninExchange(BaseModel):
    model_config = ConfigDict(extra="forbid")
    code: str = Field(min_length=1, max_length=200, description="the code of a sign-in link")


class SigninToken(BaseModel):
    token: str


@signin.post("/auth/exchange", responses={401: {"description": "unknown, used or expired code"}})
def exchange(body: SigninExchange, request: Request) -> SigninToken:
    """A sign-in link's one-time code for a token (public: the code is the credential)."""
    token = exchange_signin_code(request.app.state.db, body.code)
    if token is None:
        raise HTTPException(401, "sign-in code unknown, already used or expired")
    return SigninToken(token=token)


def list_tokens(db: Database, include_revoked: bool = False) -> list[ApiToken]:
    with db.session() as s:
        query = select(ApiToken).order_by(ApiToken.id)
        if not include_revoked:
            query = query.where(ApiToken.revoked_at.is_(None))
        return list(s.scalars(query))


def revoke_token(db: Database, ref: str) -> ApiToken:
    """Revoke the token with this id, or the one whose listed prefix is or starts with `ref`,
    or that is `ref`. The next request that presents it gets 401: every request looks its
    token up. ValueError when none or several match, or it is revoked already."""
    with db.session() as s:
        if ref.isdigit():
            found = [t for t in [s.get(ApiToken, int(ref))] if t is not None]
        elif ref.startswith(PREFIX) and len(ref) > len(PREFIX):
            head = ref[:PREFIX_LEN]
            query = select(ApiToken).where(ApiToken.prefix.startswith(head, autoescape=True))
            found = list(s.scalars(query))
            if len(ref) > PREFIX_LEN:  # the whole token was given
                found = [t for t in found if t.token_hash == hash_token(ref)]
        else:
            raise ValueError(f"{ref!r}: expected a token id or a token prefix like {PREFIX}abc123")
        if not found:
            raise ValueError(f"no token {ref!r}")
        if len(found) > 1:
            ids = ", ".join(str(t.id) for t in found)
            raise ValueError(f"{ref!r} matches several tokens ({ids}); revoke by id")
        token = found[0]
        if token.revoked_at is not None:
            raise ValueError(f"token {token.id} ({token.name!r}) is already revoked")
        token.revoked_at = utcnow()
        return token


def count_tokens(db: Database) -> int:
    with db.session() as s:
        return len(s.scalars(select(ApiToken.id).where(ApiToken.revoked_at.is_(None))).all())


def token_id(db: Database, token: str) -> int | None:
    """The id of this unrevoked token, or None; notes its use at most once a minute."""
    digest = hash_token(token)
    with db.read_session() as s:  # a read: no write lock per request on SQLite
        found = s.scalar(
            select(ApiToken).where(ApiToken.token_hash == digest, ApiToken.revoked_at.is_(None))
        )
    if found is None:
        return None
    now = utcnow()
    if found.last_used_at is None or now - found.last_used_at > timedelta(minutes=1):
        with db.session() as s:
            s.execute(update(ApiToken).where(ApiToken.id == found.id).values(last_used_at=now))
    return found.id


PUBLIC = frozenset({"/api/health", "/api/ready", "/api/openapi.json", "/api/auth/exchange"})
CHALLENGE = {"www-authenticate": "Bearer"}


def _bearer(scope: Scope) -> str | None:
    for name, value in scope["headers"]:
        if name == b"authorization":
            scheme, _, credentials = value.decode("latin-1").partition(" ")
            if scheme.lower() == "bearer" and credentials.strip():
                return credentials.strip()
            return None
    return None


class Authenticate:
    def __init__(self, app: ASGIApp, db: Database):
        self.app, self.db = app, db

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        path = scope.get("path", "")
        if scope["type"] != "http" or not path.startswith("/api/") or path in PUBLIC:
            await self.app(scope, receive, send)
            return
        token = _bearer(scope)
        if token is None:
            await send_json(send, 401, "missing bearer token", CHALLENGE)
            return
        try:
            found = await to_thread.run_sync(token_id, self.db, token)
        except (OperationalError, PoolTimeout) as e:
            detail = f"the database is unavailable or busy ({type(e).__name__}); retry shortly"
            await send_json(send, 503, detail, {"retry-after": "1"})
            return
        if found is None:
            await send_json(send, 401, "invalid or revoked token", CHALLENGE)
            return
        scope.setdefault("state", {})["token_id"] = found
        await self.app(scope, receive, send)


async def require_token(
    request: Request, credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)]
) -> int:
    """The caller's token id, as `Authenticate` found it (the bearer dependency puts the
    scheme into the API's schema); 401 where no token was checked."""
    found = getattr(request.state, "token_id", None)
    if found is None:
        raise HTTPException(401, "missing bearer token", headers={"WWW-Authenticate": "Bearer"})
    return found
