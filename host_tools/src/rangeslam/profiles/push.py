"""push-profile / get-profile: send a YAML profile to a device over the profile link, or read back
the one it runs."""

from __future__ import annotations

import argparse
import json
import sys

from ..errors import RangeslamError
from . import format as pformat
from . import signing, text
from .link import CAP_KEY_SET, LinkClient, NackError, push
from .transports import open_link

LINK_HELP = ("link URL: serial:///dev/ttyUSB0?baud=115200; can://can0 (SocketCAN, ISO-TP ids "
             "?txid=0x7E0&rxid=0x7E8; ?interface=virtual for python-can's in-process bus); "
             "can:///dev/ttyACM0?interface=slcan&bitrate=500000 (a USB-CAN adapter speaking slcan); "
             "usb://VID:PID; loop://")

PUSH_EPILOG = """examples:
  push-profile --link serial:///dev/ttyUSB0?baud=115200 tuned.yaml
  push-profile --link can://can0 --verify tuned.yaml
  push-profile --link 'can:///dev/ttyACM0?interface=slcan&bitrate=500000' --timeout 1 tuned.yaml
  push-profile --link usb://1209:0001 --seq 12 tuned.yaml
  push-profile --link serial:///dev/ttyUSB0 itof-80deg          a shipped profile, by name
  push-profile --link can://can0 --sign robot.key tuned.yaml     signed (rangeslam keygen, provision-key)
PROFILE is any profile layout (tune-profile's output, `format: rangeslam-profile/1`, a board file).
A profile without parameters is refused unless --allow-empty (it would reset the device to its
board's defaults). --verify reads the profile back and checks every parameter as the device holds it.
The sequence number is the device's running one + 1 unless --seq or the file's `sequence` sets it.
Every refusal names its reason (WRONG_SENSOR, BAD_VALUE with the parameter, STALE, NO_MEMORY, ...).
Signed profiles: a device provisioned with a public key (`rangeslam provision-key`) accepts only
profiles signed by its private key: --sign KEY signs at push time, with the sequence chosen then;
a file signed by `tune-profile --sign` carries its sequence and signature and is pushed as it is.
Refusals: UNSIGNED, WRONG_KEY, BAD_SIGNATURE (changed after signing), STALE (an older sequence).
"""

GET_EPILOG = """examples:
  get-profile --link serial:///dev/ttyUSB0?baud=115200            YAML on stdout
  get-profile --link can://can0 --out running.yaml --info
  get-profile --link 'can:///dev/ttyACM0?interface=slcan&bitrate=500000' --timeout 1
"""


def _link_args(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--link", required=True, help=LINK_HELP)
    ap.add_argument("--timeout", type=float, default=0.3, help="seconds to wait for each answer (default 0.3)")
    ap.add_argument("--retries", type=int, default=8, help="resends of an unanswered request (default 8)")
    ap.add_argument("-v", "--verbose", action="store_true", help="report resends on stderr")


def _client(args: argparse.Namespace):
    if not args.timeout > 0:
        raise RangeslamError(f"--timeout must be a positive number of seconds, got {args.timeout}")
    if args.retries < 0:
        raise RangeslamError(f"--retries must be 0 or more, got {args.retries}")
    ch = open_link(args.link)
    log = (lambda m: print(f"  {m}", file=sys.stderr)) if args.verbose else None
    return ch, LinkClient(ch, timeout_s=args.timeout, retries=args.retries, log=log)


def main_push(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="push-profile", description="Send a parameter profile to a device.",
                                 epilog=PUSH_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    _link_args(ap)
    ap.add_argument("profile", help="PROFILE.yaml, or the name of a shipped profile (rangeslam profiles)")
    ap.add_argument("--seq", type=int, help="sequence number to give the profile")
    ap.add_argument("--verify", action="store_true",
                    help="read the profile back; every parameter must be the file's (float32) and the bytes equal")
    ap.add_argument("--allow-empty", action="store_true",
                    help="push a profile with no parameters (the board's defaults)")
    ap.add_argument("--sign", metavar="KEY",
                    help="sign the profile with this Ed25519 private key (from `rangeslam keygen`)")
    ap.add_argument("--json", action="store_true", help="print the result as JSON")
    args = ap.parse_args(argv)
    return _guarded("push-profile", lambda: _push(args))


def _guarded(prog: str, body) -> int:
    """Runs a command's body: 3 for a device's refusal, 1 for any other error, else body's code."""
    try:
        return body()
    except NackError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return 3
    except RangeslamError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 1


def _push(args: argparse.Namespace) -> int:
    doc = text.read_profile(args.profile)
    if not doc.params and not args.allow_empty:
        raise RangeslamError(f"{doc.source} holds no parameters; pushing it would run the board's "
                             "defaults (pass --allow-empty if that is what you want)")
    prof = doc.device_profile()
    if args.seq is not None:
        prof.seq = args.seq
    signer = _signer(args, doc)
    ch, client = _client(args)
    try:
        seq, stored = push(client, prof, verify=args.verify, signer=signer)
        info = client.info()
    finally:
        ch.close()
    if signer is not None and not info.capabilities & CAP_KEY_SET:
        print("push-profile: warning: the device holds no signing key, so it did not check the signature "
              "(rangeslam provision-key sets one)", file=sys.stderr)
    result = {"sequence": seq, "stored": stored, "parameters": len(prof.params), "running_seq": info.running_seq,
              "resends": client.resends, "verified": bool(args.verify)}
    if args.json:
        print(json.dumps(result))
    else:
        what = "stored and scheduled" if stored else "already running (nothing written)"
        checked = f"; verified ({len(prof.params)} parameters)" if args.verify else ""
        print(f"profile {args.profile}: {len(prof.params)} parameters, sequence {seq} {what}; "
              f"device reports sequence {info.running_seq}{checked}")
    return 0

def _signer(args: argparse.Namespace, doc: text.TextProfile):
    """The signature block maker for this push: --sign's key, or the signature a signed file carries."""
    if args.sign:
        key = signing.load_private_key(args.sign)
        return lambda blob: signing.block(key, blob)
    sig = doc.metadata.get("signature")
    if sig is None:
        return None
    if not isinstance(sig, dict):
        raise RangeslamError(f"{doc.source}: `signature` must be a mapping (key_id, value)")
    if doc.sequence is None:
        raise RangeslamError(f"{doc.source}: a signed profile needs the `sequence` it was signed with")
    if args.seq is not None and args.seq != doc.sequence:
        raise RangeslamError(f"{doc.source} is signed with sequence {doc.sequence}; --seq {args.seq} would "
                             "break the signature (re-sign with --sign KEY)")
    sig_block = signing.block_from_fields(sig.get("key_id", ""), sig.get("value", ""), doc.source)
    return lambda blob: sig_block


def main_get(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="get-profile", description="Read the profile a device runs.",
                                 epilog=GET_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    _link_args(ap)
    ap.add_argument("--out", help="write the YAML here instead of stdout")
    ap.add_argument("--info", action="store_true", help="also print the device's INFO on stderr")
    args = ap.parse_args(argv)
    return _guarded("get-profile", lambda: _get(args))


def _get(args: argparse.Namespace) -> int:
    ch, client = _client(args)
    try:
        info = client.info()
        blob = client.get_profile()
    finally:
        ch.close()
    prof = pformat.decode(blob, expected_sensor=info.sensor_id)
    out = text.dump(text.from_device(prof))
    if args.info:
        print(f"sensor {pformat.sensor_name(info.sensor_id)}, sequence {info.running_seq} ({info.source}), "
              f"{len(blob)} bytes, capabilities 0x{info.capabilities:x}", file=sys.stderr)
    if args.out:
        with open(args.out, "w") as f:
            f.write(out)
    else:
        sys.stdout.write(out)
    return 0
