"""OPC UA beyond loopback: Basic256Sha256 with the server's certificate, users with a
password only.

Bound to an address other than loopback, ``serve-plant --opcua`` offers only the
endpoints of the security policy Basic256Sha256 (modes Sign and SignAndEncrypt; no
``None`` endpoint, so no session, and no password, travels in clear) and takes only the
user and password of ``PNEUMO_OPCUA_USER`` / ``PNEUMO_OPCUA_PASSWORD``.  The server's
certificate is the one given (``--cert`` DER or PEM, ``--key`` PEM), or a self-signed one
made at start into a private folder (mode 0700) removed when the server stops.  The
client's certificate is not checked against a trust list: the policy protects the
password and the data on the wire, the password the access.
"""

from __future__ import annotations

import os
import shutil
import socket
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from asyncua import ua

from pneumo.errors import InputError

#: the application URI in the server's certificate and description
APP_URI = "urn:pneumo:plant:server"
#: the endpoints offered beyond loopback
POLICIES = [ua.SecurityPolicyType.Basic256Sha256_SignAndEncrypt,
            ua.SecurityPolicyType.Basic256Sha256_Sign]


@dataclass(frozen=True)
class Certificate:
    """The server's certificate and private key files; ``folder`` is a made one's
    private folder, removed by :meth:`remove`."""

    cert: Path
    key: Path
    folder: Path | None = None

    def remove(self) -> None:
        """Remove a made certificate's folder (a given one is left alone)."""
        if self.folder is not None:
            shutil.rmtree(self.folder, ignore_errors=True)


def given_certificate(cert: str | None, key: str | None) -> Certificate | None:
    """``--cert`` and ``--key`` checked (both or neither, readable files); None when
    neither is given."""
    if cert is None and key is None:
        return None
    if cert is None or key is None:
        missing = "--key" if cert is not None else "--cert"
        raise InputError(missing, None, "a file: give --cert and --key together (the "
                         "server's certificate and its private key)")
    for option, path in (("--cert", cert), ("--key", key)):
        if not Path(path).is_file() or not os.access(path, os.R_OK):
            raise InputError(option, path, "a readable file (a certificate in DER or PEM, a "
                             "private key in PEM)")
    return Certificate(Path(cert), Path(key))


async def made_certificate() -> Certificate:
    """A self-signed certificate for this host, made into a private temporary folder."""
    from asyncua.crypto.cert_gen import setup_self_signed_certificate
    from cryptography.x509.oid import ExtendedKeyUsageOID

    folder = Path(tempfile.mkdtemp(prefix="pneumo-opcua-"))
    folder.chmod(0o700)
    cert, key = folder / "server_cert.der", folder / "server_key.pem"
    await setup_self_signed_certificate(
        key, cert, APP_URI, socket.gethostname(),
        [ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH],
        {"commonName": "pneumo plant", "organizationName": "pneumo"})
    key.chmod(0o600)
    return Certificate(cert, key, folder)


async def secure(server: Any, certificate: Certificate | None) -> Certificate:
    """Give ``server`` (asyncua, before ``start``) its certificate and only the
    Basic256Sha256 endpoints; the certificate used."""
    used = certificate or await made_certificate()
    try:
        await server.load_certificate(str(used.cert))
        await server.load_private_key(str(used.key))
    except Exception as exc:  # asyncua raises what cryptography raises
        used.remove()
        raise InputError("--cert", str(used.cert), f"a certificate and its private key that "
                         f"load ({type(exc).__name__}: {exc})") from None
    server.set_security_policy(POLICIES)
    return used
