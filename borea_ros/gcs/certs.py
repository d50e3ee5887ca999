"""``borea certs``: the link's certificate authority and its vehicle / ground-station / observer certificates.

One CA per vehicle fleet (``ca.pem`` + ``ca.key``); each endpoint gets ``<role>.pem`` + ``<role>.key``
signed by it. The role is the certificate's subject common name (``borea-<role>`` or
``borea-<role>-<label>``): the vehicle's Zenoh access control maps that name to what the peer may do
(``borea_msgs_schema.gcs_link``). Every certificate carries a subjectAltName for the names and
addresses it is reached at (rustls, Zenoh's TLS, refuses an endpoint whose name or address is not in it).

Keys are ECDSA P-256 (what rustls accepts, small and fast), written 0600 in a 0700 folder; nothing is
overwritten without ``force``. Rotation (``rotate``): a new key and certificate for a role from the same
CA; the old pair is kept as ``<role>.pem.old`` / ``<role>.key.old`` until the next rotation. Expiry:
``valid_days`` (config/gcs.yaml ``certs``); :func:`check_certificate` reads a certificate back and says in
one line what is wrong (expired, not yet valid, another CA, no key, bad file).
"""

from __future__ import annotations

import datetime as dt
import ipaddress
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from cryptography import x509
from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

from borea_msgs_schema.gcs_link import ROLES

__all__ = ["ROLES", "CertError", "IssuedCert", "check_certificate", "common_name", "ensure_ca",
           "issue", "role_of_common_name"]

_PREFIX = "borea-"
_KEY_MODE = 0o600
_DIR_MODE = 0o700


class CertError(ValueError):
    """A certificate problem, in one line (the CLI prints it and exits 2)."""


@dataclass(frozen=True)
class IssuedCert:
    role: str
    common_name: str
    cert: Path
    key: Path
    not_after: dt.datetime


def common_name(role: str, label: str = "") -> str:
    """``borea-<role>[-<label>]``. Raises CertError for an unknown role or a label with odd characters."""
    if role not in ROLES:
        raise CertError(f"unknown role {role!r} (known: {', '.join(ROLES)})")
    if label and not all(c.isalnum() or c in "-_" for c in label):
        raise CertError(f"label {label!r}: use letters, digits, '-' and '_' only")
    return f"{_PREFIX}{role}" + (f"-{label}" if label else "")


def role_of_common_name(cn: str) -> str | None:
    """The role a common name carries (``borea-ground-2`` → ``ground``), None if it carries none."""
    if not cn.startswith(_PREFIX):
        return None
    role = cn[len(_PREFIX):].split("-", 1)[0]
    return role if role in ROLES else None


def _now() -> dt.datetime:
    return dt.datetime.now(dt.UTC)


def _write(path: Path, data: bytes, mode: int, force: bool) -> None:
    if path.exists() and not force:
        raise CertError(f"{path} exists: not overwritten (--force replaces it, --rotate renews a role)")
    tmp = path.with_name(path.name + ".tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, mode)
    try:
        os.write(fd, data)
    finally:
        os.close(fd)
    os.chmod(tmp, mode)
    os.replace(tmp, path)


def _key_pem(key: ec.EllipticCurvePrivateKey) -> bytes:
    return key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                             serialization.NoEncryption())


def _load_key(path: Path) -> ec.EllipticCurvePrivateKey:
    try:
        key = serialization.load_pem_private_key(path.read_bytes(), None)
    except FileNotFoundError:
        raise CertError(f"{path}: no such key file") from None
    except (ValueError, TypeError) as exc:
        raise CertError(f"{path}: not a PEM private key ({exc})") from None
    if not isinstance(key, ec.EllipticCurvePrivateKey):
        raise CertError(f"{path}: not an EC private key")
    return key


def load_certificate(path: Path) -> x509.Certificate:
    """The PEM certificate at ``path``. Raises CertError (one line)."""
    try:
        return x509.load_pem_x509_certificate(Path(path).read_bytes())
    except FileNotFoundError:
        raise CertError(f"{path}: no such certificate file") from None
    except IsADirectoryError:
        raise CertError(f"{path}: is a folder, not a certificate file") from None
    except ValueError as exc:
        raise CertError(f"{path}: not a PEM certificate ({exc})") from None


def ensure_ca(folder: Path, valid_days: int, force: bool = False) -> tuple[Path, Path, bool]:
    """The CA of ``folder`` (``ca.pem``, ``ca.key``): created if absent (or with ``force``).

    Returns (cert path, key path, created)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    os.chmod(folder, _DIR_MODE)
    cert_p, key_p = folder / "ca.pem", folder / "ca.key"
    if cert_p.exists() and key_p.exists() and not force:
        check_certificate(cert_p)
        return cert_p, key_p, False
    if (cert_p.exists() or key_p.exists()) and not force:
        raise CertError(f"{folder}: half a CA (ca.pem or ca.key missing); --force makes a new one")
    key = ec.generate_private_key(ec.SECP256R1())
    name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, f"{_PREFIX}ca"),
                      x509.NameAttribute(NameOID.ORGANIZATION_NAME, "Borea GNC link")])
    now = _now()
    cert = (x509.CertificateBuilder().subject_name(name).issuer_name(name).public_key(key.public_key())
            .serial_number(x509.random_serial_number())
            .not_valid_before(now - dt.timedelta(minutes=5))
            .not_valid_after(now + dt.timedelta(days=valid_days))
            .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
            .add_extension(x509.KeyUsage(digital_signature=True, key_cert_sign=True, crl_sign=True,
                                         content_commitment=False, key_encipherment=False,
                                         data_encipherment=False, key_agreement=False,
                                         encipher_only=False, decipher_only=False), critical=True)
            .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()), critical=False)
            .sign(key, hashes.SHA256()))
    _write(key_p, _key_pem(key), _KEY_MODE, force=True)
    _write(cert_p, cert.public_bytes(serialization.Encoding.PEM), 0o644, force=True)
    return cert_p, key_p, True


def _san(names: Sequence[str]) -> x509.SubjectAlternativeName:
    entries: list[x509.GeneralName] = []
    for n in dict.fromkeys(names):
        try:
            entries.append(x509.IPAddress(ipaddress.ip_address(n)))
        except ValueError:
            if not n or any(c.isspace() for c in n):
                raise CertError(f"subjectAltName {n!r}: not a host name or an IP address") from None
            entries.append(x509.DNSName(n))
    return x509.SubjectAlternativeName(entries)


def issue(folder: Path, role: str, names: Sequence[str], valid_days: int, *, label: str = "",
          force: bool = False, rotate: bool = False, not_before: dt.datetime | None = None,
          file_stem: str | None = None) -> IssuedCert:
    """Key + certificate of ``role`` signed by the CA of ``folder`` (which must exist: :func:`ensure_ca`).

    ``names``: subjectAltName entries (host names and/or IP addresses; ``localhost`` and ``127.0.0.1`` are
    always added). ``rotate``: the existing pair becomes ``*.old`` and a new one is written. ``not_before``
    (tests): back-date the validity window, e.g. to make an expired certificate.

    Raises
    ------
    CertError
        Unknown role, no CA, an existing pair without ``force``/``rotate``, a bad name (one line).
    """
    folder = Path(folder)
    cn = common_name(role, label)
    stem = file_stem or (role if not label else f"{role}-{label}")
    cert_p, key_p = folder / f"{stem}.pem", folder / f"{stem}.key"
    ca_cert = load_certificate(folder / "ca.pem")
    ca_key = _load_key(folder / "ca.key")
    if rotate:
        for p in (cert_p, key_p):
            if p.exists():
                os.replace(p, p.with_name(p.name + ".old"))
    key = ec.generate_private_key(ec.SECP256R1())
    start = not_before or (_now() - dt.timedelta(minutes=5))
    end = start + dt.timedelta(days=valid_days)
    if end > ca_cert.not_valid_after_utc:
        end = ca_cert.not_valid_after_utc
    cert = (x509.CertificateBuilder()
            .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, cn),
                                     x509.NameAttribute(NameOID.ORGANIZATION_NAME, "Borea GNC link")]))
            .issuer_name(ca_cert.subject).public_key(key.public_key())
            .serial_number(x509.random_serial_number()).not_valid_before(start).not_valid_after(end)
            .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
            .add_extension(_san([*names, "localhost", "127.0.0.1"]), critical=False)
            .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH,
                                                  ExtendedKeyUsageOID.CLIENT_AUTH]), critical=False)
            .add_extension(x509.AuthorityKeyIdentifier.from_issuer_public_key(ca_key.public_key()),
                           critical=False)
            .sign(ca_key, hashes.SHA256()))
    _write(key_p, _key_pem(key), _KEY_MODE, force or rotate)
    _write(cert_p, cert.public_bytes(serialization.Encoding.PEM), 0o644, force or rotate)
    return IssuedCert(role, cn, cert_p, key_p, end)


def check_certificate(cert_path: Path, ca_path: Path | None = None, key_path: Path | None = None,
                      now: dt.datetime | None = None) -> x509.Certificate:
    """Read a certificate and refuse it in one line if it is expired, not yet valid, not signed by the CA
    at ``ca_path`` (when given) or does not match the key at ``key_path`` (when given)."""
    cert = load_certificate(cert_path)
    now = now or _now()
    if now > cert.not_valid_after_utc:
        raise CertError(f"{cert_path}: certificate expired on {cert.not_valid_after_utc:%Y-%m-%d %H:%M} UTC "
                        f"(renew it: borea certs --rotate ROLE)")
    if now < cert.not_valid_before_utc:
        raise CertError(f"{cert_path}: certificate not valid before "
                        f"{cert.not_valid_before_utc:%Y-%m-%d %H:%M} UTC (check this machine's clock)")
    if ca_path is not None:
        ca = load_certificate(ca_path)
        try:
            cert.verify_directly_issued_by(ca)
        except (ValueError, TypeError, InvalidSignature):
            raise CertError(f"{cert_path}: not signed by the CA {ca_path}") from None
    if key_path is not None:
        key = _load_key(Path(key_path))
        pub = serialization.PublicFormat.SubjectPublicKeyInfo
        if key.public_key().public_bytes(serialization.Encoding.DER, pub) != cert.public_key().public_bytes(
                serialization.Encoding.DER, pub):
            raise CertError(f"{key_path}: this key does not belong to the certificate {cert_path}")
        mode = Path(key_path).stat().st_mode & 0o077
        if mode:
            raise CertError(f"{key_path}: private key readable by others (mode {oct(mode)}); chmod 600 it")
    return cert
