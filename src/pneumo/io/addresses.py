"""Network addresses as the servers (``pneumo serve``, ``pneumo serve-plant``) judge them."""

from __future__ import annotations

import ipaddress

#: host names that mean this computer only
LOOPBACK_NAMES = ("localhost", "localhost.localdomain")


def is_loopback(host: str) -> bool:
    """Whether ``host`` (a name or an address) is this computer only.

    >>> is_loopback("127.0.0.1"), is_loopback("::1"), is_loopback("0.0.0.0")
    (True, True, False)
    >>> is_loopback("LOCALHOST")
    True
    """
    if host.lower() in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def exposure_warning(host: str, reach: str, instead: str) -> str | None:
    """The one line a server prints when it listens beyond loopback; None on loopback.

    Parameters
    ----------
    host : str
        The address listened on.
    reach : str
        What anyone who can reach it can do ("run simulations").
    instead : str
        The option that keeps it to this computer ("--host 127.0.0.1").

    >>> exposure_warning("127.0.0.1", "run simulations", "--host 127.0.0.1") is None
    True
    >>> print(exposure_warning("0.0.0.0", "run simulations", "--host 127.0.0.1"))
    pneumo: warning: listening on 0.0.0.0, reachable from other computers; anyone who can \
reach it can run simulations (use --host 127.0.0.1 for this computer only)
    """
    if is_loopback(host):
        return None
    return (f"pneumo: warning: listening on {host}, reachable from other computers; anyone "
            f"who can reach it can {reach} (use {instead} for this computer only)")
