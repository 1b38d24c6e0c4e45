"""Zenoh session configurations for the service and its client, safe by default.

The embedded default opens a router listening on ``tcp/127.0.0.1:7447`` (loopback
only) with multicast and gossip scouting off. A user configuration (a JSON5 file, a
JSON5 string, a dict or a ``zenoh.Config``) is the starting point: TLS, user/password
authentication (``transport/auth/usrpwd``) and access control are set there. Only
values it leaves unset are filled in, and explicit ``connect``/``listen`` arguments
override it.

Message size
------------
The service's session receives no message larger than ``max_message_size`` (Zenoh's
``transport/link/rx/max_message_size``, :data:`MESSAGE_SIZE_KEY`; Zenoh's default is
1 GiB). A larger message arrives in fragments that Zenoh stops collecting past the cap:
it is dropped before it is buffered, never reaches the service, and its sender gets no
reply (measured on ``uvms-plan serve``: a 50 MB body raised the server's peak RSS by
48 MB without the cap and by 6 MB with it; the link and the sender's later requests were
unaffected). The
service sets it to its body limit + 1 MiB (so a body a little over the limit still gets
an ``invalid_request`` reply) unless the configuration sets it. As an embedded router
the cap also applies to traffic between other sessions routed through it; joined to a
zenohd router, that router's own configuration decides what it buffers.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import zenoh

from models import json_codec
from models.errors import InvalidRequestError

__all__ = [
    "DEFAULT_ENDPOINT",
    "DEFAULT_PREFIX",
    "MESSAGE_SIZE_KEY",
    "client_config",
    "load_config",
    "server_config",
]

#: Where the embedded router listens, and where clients connect, by default.
DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
#: The key-space prefix of a service by default (``<prefix>/plan``, ``<prefix>/check``, ...).
DEFAULT_PREFIX = "uvms/planner"

#: Zenoh's configuration key for the largest message a session receives [bytes].
MESSAGE_SIZE_KEY = "transport/link/rx/max_message_size"
_ZENOH_DEFAULT_MESSAGE_SIZE = 1 << 30

ConfigLike = zenoh.Config | Mapping[str, Any] | str | os.PathLike | None


def load_config(config: ConfigLike) -> zenoh.Config:
    """A ``zenoh.Config`` from a file path, a JSON5 string, a dict, or a Config.

    Raises
    ------
    InvalidRequestError
        The file does not exist or the text is not a valid Zenoh configuration.
    """
    if config is None:
        return zenoh.Config()
    if isinstance(config, zenoh.Config):
        return config
    try:
        if isinstance(config, Mapping):
            return zenoh.Config.from_json5(json_codec.dumps(config))
        text = os.fspath(config)
        if isinstance(config, str) and text.lstrip().startswith("{"):
            return zenoh.Config.from_json5(text)
        if not Path(text).is_file():
            raise InvalidRequestError(f"config: no such file {text!r}", field="config")
        return zenoh.Config.from_file(text)
    except zenoh.ZError as exc:
        raise InvalidRequestError(
            f"config: not a valid Zenoh configuration: {exc}", field="config"
        ) from None


def _get(cfg: zenoh.Config, key: str) -> Any:
    return json.loads(cfg.get_json(key))


def _set(cfg: zenoh.Config, key: str, value: Any) -> None:
    cfg.insert_json5(key, json_codec.dumps(value))


def _endpoints(value: str | Sequence[str] | None) -> list[str]:
    if value is None:
        return []
    return [value] if isinstance(value, str) else list(value)


def _listen_unset(cfg: zenoh.Config) -> bool:
    # Unset, Zenoh reports its per-mode default {"router": [...], "peer": [...]}.
    return isinstance(_get(cfg, "listen/endpoints"), dict)


def _scouting_off_unless_set(cfg: zenoh.Config) -> None:
    for key in ("scouting/multicast/enabled", "scouting/gossip/enabled"):
        if _get(cfg, key) is None:
            _set(cfg, key, False)


def server_config(
    config: ConfigLike = None,
    *,
    connect: str | Sequence[str] | None = None,
    listen: str | Sequence[str] | None = None,
    max_message_size: int | None = None,
) -> zenoh.Config:
    """The service's session configuration.

    Mode, when the configuration does not set it: ``router`` (embedded) without connect
    endpoints; ``client`` with connect endpoints and nothing to listen on; ``peer`` with
    both. Listen endpoints, when unset, are ``tcp/127.0.0.1:7447`` for a router and
    ``tcp/127.0.0.1:0`` for a peer: never all interfaces unless asked for.

    Parameters
    ----------
    config
        User configuration (see :func:`load_config`).
    connect
        Endpoints of an existing router (zenohd) to join, e.g. ``"tcp/10.0.0.2:7447"``.
    listen
        Endpoints to listen on.
    max_message_size
        Largest message received [bytes] (see the module notes), unless the
        configuration sets :data:`MESSAGE_SIZE_KEY`; None leaves Zenoh's default.
    """
    cfg = load_config(config)
    connect_eps, listen_eps = _endpoints(connect), _endpoints(listen)
    if connect_eps:
        _set(cfg, "connect/endpoints", connect_eps)
    if listen_eps:
        _set(cfg, "listen/endpoints", listen_eps)
    has_connect = bool(_get(cfg, "connect/endpoints"))
    mode = _get(cfg, "mode")
    if mode is None:
        if not has_connect:
            mode = "router"
        elif _listen_unset(cfg):
            mode = "client"
        else:
            mode = "peer"
        _set(cfg, "mode", mode)
    if _listen_unset(cfg) and mode in ("router", "peer"):
        _set(cfg, "listen/endpoints", [DEFAULT_ENDPOINT if mode == "router" else "tcp/127.0.0.1:0"])
    _scouting_off_unless_set(cfg)
    if max_message_size is not None and _get(cfg, MESSAGE_SIZE_KEY) == _ZENOH_DEFAULT_MESSAGE_SIZE:
        _set(cfg, MESSAGE_SIZE_KEY, int(max_message_size))
    return cfg


def client_config(
    config: ConfigLike = None, *, connect: str | Sequence[str] | None = None
) -> zenoh.Config:
    """A client session configuration.

    Mode ``client`` unless the configuration says otherwise; connect endpoints from
    ``connect``, else from the configuration, else ``tcp/127.0.0.1:7447``; scouting off
    unless set. Credentials (``transport/auth/usrpwd``) and TLS come from ``config``.
    """
    cfg = load_config(config)
    connect_eps = _endpoints(connect)
    if connect_eps:
        _set(cfg, "connect/endpoints", connect_eps)
    elif not _get(cfg, "connect/endpoints"):
        _set(cfg, "connect/endpoints", [DEFAULT_ENDPOINT])
    if _get(cfg, "mode") is None:
        _set(cfg, "mode", "client")
    _scouting_off_unless_set(cfg)
    return cfg
