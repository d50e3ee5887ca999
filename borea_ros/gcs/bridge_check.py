"""The vehicle end's inputs, checked before the graph starts (``borea run ... --gcs-link``): one line."""

from __future__ import annotations

from pathlib import Path

from borea_ros.gcs.certs import check_certificate
from borea_ros.gcs.config import load_gcs_config, parse_endpoint

__all__ = ["check_vehicle_link"]


def check_vehicle_link(listen: str, certs_dir: str | None, config_dir: str | None = None) -> None:
    """Raises ValueError / CertError / ConfigError (one line) for a bad endpoint, link config or certificate
    (``certs_dir`` None: the gcs_bridge params-file's)."""
    from borea_ros.params import load_node_params

    params = load_node_params("gcs_bridge", params_type=None)
    cfg = load_gcs_config(Path(config_dir) / "gcs.yaml" if config_dir else None)
    parse_endpoint(listen, cfg.link.port)
    folder = Path(certs_dir or params["certs_dir"])
    stem = params["identity"]
    check_certificate(folder / f"{stem}.pem", folder / "ca.pem", folder / f"{stem}.key")
