"""``[HOST:]PORT`` and ``ws://HOST:PORT`` as the command line takes them (ConfigError on
anything else: the CLI turns it into one line and exit status 2)."""

from __future__ import annotations

import ipaddress
import re
from urllib.parse import urlsplit

from ei_coordination.config import ConfigError

__all__ = ["DEFAULT_HOST", "FOXGLOVE_PORT", "VIEW_PORT", "parse_address", "parse_ws_url",
           "url_host"]

DEFAULT_HOST = "127.0.0.1"
FOXGLOVE_PORT = 8765  # Foxglove's own default
VIEW_PORT = 8080

_HOSTNAME = re.compile(r"^(?=.{1,253}$)[A-Za-z0-9](?:[A-Za-z0-9-]{0,61}[A-Za-z0-9])?"
                       r"(?:\.[A-Za-z0-9](?:[A-Za-z0-9-]{0,61}[A-Za-z0-9])?)*$")


def _host(text: str, flag: str, whole: str) -> str:
    if text.startswith("[") and text.endswith("]"):
        text = text[1:-1]
        try:
            return str(ipaddress.IPv6Address(text))
        except ValueError:
            raise ConfigError(f"{flag}: {whole!r} is not [HOST:]PORT (bad IPv6 address)") from None
    try:
        return str(ipaddress.IPv4Address(text))
    except ValueError:
        pass
    if _HOSTNAME.match(text) and not text.replace(".", "").isdigit():
        return text
    raise ConfigError(f"{flag}: {whole!r} is not [HOST:]PORT (bad host {text[:40]!r})")


def _port(text: str, flag: str, whole: str) -> int:
    if not text.isdigit() or len(text) > 5 or int(text) > 65535:
        raise ConfigError(f"{flag}: {whole[:60]!r} is not [HOST:]PORT (the port must be "
                          "0-65535; 0 picks a free one)")
    return int(text)


def parse_address(text: str, flag: str, default_port: int) -> tuple[str, int]:
    """``PORT``, ``HOST:PORT``, ``[IPV6]:PORT`` or ``HOST`` -> (host, port); the default
    host is 127.0.0.1 (this machine only), port 0 means any free port."""
    text = text.strip()
    if not text:
        raise ConfigError(f"{flag}: an empty address; give [HOST:]PORT, e.g. 127.0.0.1:{default_port}")
    if text.isdigit():
        return DEFAULT_HOST, _port(text, flag, text)
    host, sep, port = text.rpartition(":")
    if not sep or (host.count(":") and not host.startswith("[")):
        return _host(text, flag, text), default_port  # a bare host (IPv6 must be bracketed)
    return _host(host, flag, text), _port(port, flag, text)


def parse_ws_url(text: str, flag: str = "--connect") -> str:
    """A ``ws://HOST:PORT`` URL (the Foxglove server to draw), normalized."""
    try:
        parts = urlsplit(text.strip())
        port = parts.port
    except ValueError:
        raise ConfigError(f"{flag}: {text[:60]!r} is not a ws://HOST:PORT URL") from None
    if parts.scheme not in ("ws", "wss") or not parts.hostname or parts.path not in ("", "/") \
            or parts.query or parts.fragment:
        raise ConfigError(f"{flag}: {text[:60]!r} is not a ws://HOST:PORT URL")
    host = _host(parts.hostname if ":" not in parts.hostname else f"[{parts.hostname}]", flag, text)
    return f"{parts.scheme}://{url_host(host)}:{port or FOXGLOVE_PORT}"


def url_host(host: str) -> str:
    """A host as it goes into a URL (IPv6 bracketed)."""
    return f"[{host}]" if ":" in host else host
