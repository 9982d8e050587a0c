"""A token for the studio when it listens beyond this machine.

On loopback nobody else can reach the studio, and no token is asked. On any other address the
studio makes a random token at start and prints it once; a request carries it as `?token=` the
first time and in a cookie after that. Everything is checked — pages, files, the camera image
and the websocket the page talks over — before the application sees it: a request without the
token gets 401, a websocket is closed.
"""

from __future__ import annotations

import ipaddress
import secrets
from collections.abc import Awaitable, Callable, MutableMapping
from http.cookies import SimpleCookie
from typing import Any
from urllib.parse import parse_qs

COOKIE = "demoplan_studio"

Scope = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[MutableMapping[str, Any]]]
Send = Callable[[MutableMapping[str, Any]], Awaitable[None]]
App = Callable[[Scope, Receive, Send], Awaitable[None]]


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def new_token() -> str:
    return secrets.token_urlsafe(24)


class TokenGate:
    """ASGI middleware: only requests with the token (query or cookie) get through."""

    token: str = ""

    def __init__(self, app: App) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        token = type(self).token
        if scope["type"] not in ("http", "websocket") or not token:
            await self.app(scope, receive, send)
            return
        query = parse_qs(scope.get("query_string", b"").decode()).get("token", [""])[0]
        cookies = SimpleCookie(_header(scope, b"cookie"))
        by_cookie = COOKIE in cookies and secrets.compare_digest(cookies[COOKIE].value, token)
        by_query = bool(query) and secrets.compare_digest(query, token)
        if not (by_cookie or by_query):
            if scope["type"] == "websocket":
                await send({"type": "websocket.close", "code": 1008})
                return
            await send(
                {
                    "type": "http.response.start",
                    "status": 401,
                    "headers": [(b"content-type", b"text/plain; charset=utf-8")],
                }
            )
            await send(
                {
                    "type": "http.response.body",
                    "body": b"the studio needs its token: open the address it printed",
                }
            )
            return
        if by_query and not by_cookie and scope["type"] == "http":

            async def remembering(message: MutableMapping[str, Any]) -> None:
                if message["type"] == "http.response.start":
                    cookie = f"{COOKIE}={token}; HttpOnly; SameSite=Strict; Path=/"
                    message["headers"] = [
                        *message.get("headers", []),
                        (b"set-cookie", cookie.encode()),
                    ]
                await send(message)

            await self.app(scope, receive, remembering)
            return
        await self.app(scope, receive, send)


def _header(scope: Scope, name: bytes) -> str:
    for key, value in scope.get("headers", []):
        if key.lower() == name:
            return str(value.decode("latin-1"))
    return ""
