"""`rangeslam keygen` and `rangeslam provision-key`: the Ed25519 key pair that signs profiles, and the
set-once provisioning of its public key on a device (docs/protocols/profile-link.md)."""

from __future__ import annotations

import argparse
import sys

from ..errors import RangeslamError
from ..profiles import signing
from ..profiles.link import NackError

KEYGEN_EPILOG = """examples:
  rangeslam keygen --out robot.key                 robot.key (private, mode 0600) and robot.key.pub
  rangeslam keygen --out keys/fleet.key --pub keys/fleet.pub
  rangeslam provision-key --link serial:///dev/ttyUSB0 robot.key.pub
  push-profile --link serial:///dev/ttyUSB0 --sign robot.key tuned.yaml
Keep the private key off the robot: whoever holds it can change what the robot runs.
"""

PROVISION_EPILOG = """examples:
  rangeslam provision-key --link serial:///dev/ttyUSB0?baud=115200 robot.key.pub
  rangeslam provision-key --link can://can0 --query          show the key the device holds
A device takes one key, once (stored power-loss safe beside its profile slots); from then on it
accepts only profiles signed by that key's private half, with a sequence newer than the running one.
Provisioning the same key again is harmless; another key is refused (KEY_SET). Provision before the
robot leaves the bench: a device without a key accepts a key from anyone who reaches its link.
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("keygen", help="make an Ed25519 key pair for signing profiles",
                       description="Write a new Ed25519 private key (PKCS#8 PEM, readable by you only) and "
                                   "its public key (one line, ed25519:<hex>), and print the public key.",
                       epilog=KEYGEN_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, help="private key file to write")
    p.add_argument("--pub", help="public key file to write (default: OUT.pub)")
    p.add_argument("--force", action="store_true", help="replace existing key files")
    p.set_defaults(func=run_keygen)

    from ..profiles.push import _link_args  # the link options every link command shares

    q = sub.add_parser("provision-key", help="store a public key on a device, once, so it accepts only signed profiles",
                       description="Provision a device's profile-signing public key over the profile link.",
                       epilog=PROVISION_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    _link_args(q)
    q.add_argument("key", nargs="?", help="public key file (KEY.pub from keygen; a private key file works too)")
    q.add_argument("--query", action="store_true", help="only print the key the device holds")
    q.set_defaults(func=run_provision)


def run_keygen(args: argparse.Namespace) -> int:
    priv, pub, raw = signing.generate(args.out, args.pub, force=args.force)
    print(signing.public_text(raw))
    print(f"private key {priv} (keep it secret), public key {pub}", file=sys.stderr)
    return 0


def run_provision(args: argparse.Namespace) -> int:
    from ..profiles.push import _client

    if not args.query and not args.key:
        raise RangeslamError("give the public key file to provision, or --query")
    want = None if args.query else signing.load_public_key(args.key)
    ch, client = _client(args)
    try:
        held, stored = client.key(want)
    except NackError as exc:
        if exc.name == "UNSUPPORTED":
            raise RangeslamError("the device cannot hold a signing key (no key block in its flash, or an "
                                 "older firmware)") from None
        raise
    finally:
        ch.close()
    if held is None:
        print("device holds no signing key: it accepts unsigned profiles")
    elif want is None:
        print(f"device key {signing.public_text(held)}")
    else:
        what = "provisioned" if stored else "already provisioned (nothing written)"
        print(f"device key {signing.public_text(held)} {what}; only profiles signed by it are accepted now")
    return 0
