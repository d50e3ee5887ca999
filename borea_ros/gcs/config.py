"""config/gcs.yaml → :class:`GcsConfig` (the link's numbers, shared by the vehicle and the ground side)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from borea_msgs_schema.gcs_link import ROLES, link_key
from borea_sim.config import load_config, spec
from borea_sim.supervisor.link_loss import LinkLossPolicy

__all__ = ["GcsConfig", "LinkLossPolicy", "load_gcs_config", "parse_endpoint"]


@dataclass(frozen=True)
class LinkSettings:
    key_prefix: str
    port: int = spec(ge=1, le=65535)
    heartbeat_period_s: float = spec(gt=0.0)
    link_timeout_s: float = spec(gt=0.0)
    lease_s: float = spec(gt=0.0)
    connect_timeout_s: float = spec(gt=0.0)


@dataclass(frozen=True)
class CommonNames:
    """Certificate subject common names → role (the access control's subjects)."""

    vehicle: tuple[str, ...] = ()
    ground: tuple[str, ...] = ()
    observer: tuple[str, ...] = ()


@dataclass(frozen=True)
class VehicleSettings:
    common_names: CommonNames
    failsafe: LinkLossPolicy
    watchdog_period_s: float = spec(gt=0.0)


@dataclass(frozen=True)
class CertSettings:
    valid_days: int = spec(ge=1)
    ca_valid_days: int = spec(ge=1)


@dataclass(frozen=True)
class GroundSettings:
    certs_dir: str
    identity: str


@dataclass(frozen=True)
class GcsConfig:
    link: LinkSettings
    vehicle: VehicleSettings
    certs: CertSettings
    ground: GroundSettings

    def __post_init__(self) -> None:
        link_key(self.link.key_prefix, "x")  # a bad prefix is one line here

    def key(self, topic: str) -> str:
        return link_key(self.link.key_prefix, topic)

    def roles(self) -> dict[str, tuple[str, ...]]:
        return {r: tuple(getattr(self.vehicle.common_names, r)) for r in ROLES}

    def role_of(self, common_name: str | None) -> str | None:
        """The role a peer's certificate common name carries on this vehicle (None: none)."""
        return next((role for role, names in self.roles().items() if common_name in names), None)


def load_gcs_config(path: str | Path | None = None) -> GcsConfig:
    """config/gcs.yaml (or ``path``). Raises ConfigError (one line) for a bad file or value."""
    return load_config(GcsConfig, "gcs.yaml", path or None)


def parse_endpoint(text: str, default_port: int) -> tuple[str, int]:
    """``tls/HOST:PORT`` (or ``tls/HOST``) → (host, port); anything else is one line of ValueError."""
    proto, sep, rest = str(text).partition("/")
    if not sep or proto != "tls" or not rest:
        raise ValueError(f"link endpoint {text!r}: expected tls/HOST:PORT (mutual TLS is the only transport)")
    if rest.startswith("["):  # [IPv6]:port
        host, _, port = rest[1:].partition("]")
        port = port.lstrip(":")
    elif ":" in rest:
        host, _, port = rest.rpartition(":")
    else:
        host, port = rest, ""
    if not host:
        raise ValueError(f"link endpoint {text!r}: no host")
    try:
        n = int(port) if port else default_port
    except ValueError:
        raise ValueError(f"link endpoint {text!r}: port {port!r} is not a number") from None
    if not 1 <= n <= 65535:
        raise ValueError(f"link endpoint {text!r}: port {n} outside 1..65535")
    return host, n
