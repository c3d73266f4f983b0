"""Signed profiles, host side (docs/protocols/profile-link.md, "Signed profiles"): Ed25519 keys and
the signature block that follows a profile on the link. Signing uses the `cryptography` package; the
device verifies with Monocypher (drivers/src/link/signature.c), and the tests check the two agree.

Key files: the private key is PKCS#8 PEM (`-----BEGIN PRIVATE KEY-----`, what `openssl genpkey
-algorithm ed25519` writes), readable by its owner only. The public key file is one line,
`ed25519:<64 hex digits>`; a PEM public key (`openssl pkey -pubout`) is read as well.
"""

from __future__ import annotations

import os
import re
import struct
from pathlib import Path

from ..errors import InputError

SIG_MAGIC = 0x47535352  # "RSSG"
ALG_ED25519 = 1
BLOCK_BYTES = 80
KEY_ID_BYTES = 8
PUBLIC_PREFIX = "ed25519:"


def _crypto():
    try:
        from cryptography.hazmat.primitives import serialization
        from cryptography.hazmat.primitives.asymmetric import ed25519
    except ImportError:  # pragma: no cover - a dependency of the package
        raise InputError("signing needs the `cryptography` package (pip install cryptography)") from None
    return serialization, ed25519


def _read(path: str | Path, what: str) -> bytes:
    p = Path(path)
    if p.is_dir():
        raise InputError(f"{what} {p} is a directory, not a key file")
    try:
        return p.read_bytes()
    except FileNotFoundError:
        raise InputError(f"{what} {p} not found (make one with `rangeslam keygen --out KEY`)") from None
    except OSError as exc:
        raise InputError(f"{what} {p}: cannot read: {exc.strerror}") from None


def load_private_key(path: str | Path):
    """The Ed25519 private key in a PKCS#8 PEM file (InputError naming the problem otherwise)."""
    serialization, ed25519 = _crypto()
    data = _read(path, "private key")
    if b"PRIVATE KEY" not in data:
        raise InputError(f"private key {path}: not a PEM private key (expected a file from `rangeslam keygen`)")
    try:
        key = serialization.load_pem_private_key(data, password=None)
    except (ValueError, TypeError) as exc:
        raise InputError(f"private key {path}: unreadable PEM ({exc})") from None
    if not isinstance(key, ed25519.Ed25519PrivateKey):
        raise InputError(f"private key {path}: a {type(key).__name__.replace('PrivateKey', '')} key, "
                         "not Ed25519")
    return key


def public_bytes(private_key) -> bytes:
    serialization, _ = _crypto()
    return private_key.public_key().public_bytes(serialization.Encoding.Raw, serialization.PublicFormat.Raw)


def public_text(pub: bytes) -> str:
    return PUBLIC_PREFIX + pub.hex()


def parse_public(text: str, origin: str = "public key") -> bytes:
    """32 bytes from `ed25519:<hex>` or bare hex."""
    t = text.strip().removeprefix(PUBLIC_PREFIX)
    if not re.fullmatch(r"[0-9a-fA-F]{64}", t):
        raise InputError(f"{origin}: expected `ed25519:` and 64 hex digits (a file from `rangeslam keygen`)")
    return bytes.fromhex(t)


def load_public_key(path: str | Path) -> bytes:
    """The 32-byte Ed25519 public key in a `.pub` file (`ed25519:<hex>`, or PEM) or a private key file."""
    data = _read(path, "public key")
    if b"PRIVATE KEY" in data:
        return public_bytes(load_private_key(path))
    if b"PUBLIC KEY" in data:
        serialization, ed25519 = _crypto()
        try:
            key = serialization.load_pem_public_key(data)
        except (ValueError, TypeError) as exc:
            raise InputError(f"public key {path}: unreadable PEM ({exc})") from None
        if not isinstance(key, ed25519.Ed25519PublicKey):
            raise InputError(f"public key {path}: not an Ed25519 key")
        return key.public_bytes(serialization.Encoding.Raw, serialization.PublicFormat.Raw)
    try:
        text = data.decode("ascii")
    except UnicodeDecodeError:
        raise InputError(f"public key {path}: not text (expected `ed25519:<64 hex digits>`)") from None
    return parse_public(text, f"public key {path}")


def generate(out: str | Path, pub_out: str | Path | None = None, force: bool = False) -> tuple[Path, Path, bytes]:
    """Writes a new private key to out (mode 0600) and its public key to pub_out (default out + .pub).
    Returns (private path, public path, public key bytes). Never overwrites unless force."""
    serialization, ed25519 = _crypto()
    priv = Path(out)
    pub = Path(pub_out) if pub_out is not None else priv.with_name(priv.name + ".pub")
    for p in (priv, pub):
        if p.is_dir():
            raise InputError(f"{p} is a directory; give a file name")
        if p.exists() and not force:
            raise InputError(f"{p} exists; refusing to overwrite a key (pass --force to replace it)")
        if not p.parent.is_dir():
            raise InputError(f"{p.parent} does not exist")
    key = ed25519.Ed25519PrivateKey.generate()
    pem = key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                            serialization.NoEncryption())
    if priv.exists():
        priv.unlink()
    fd = os.open(priv, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "wb") as f:
        f.write(pem)
    raw = public_bytes(key)
    pub.write_text(public_text(raw) + "\n", encoding="ascii")
    return priv, pub, raw


def key_id(pub: bytes) -> bytes:
    return pub[:KEY_ID_BYTES]


def block(private_key, blob: bytes) -> bytes:
    """The 80-byte signature block over the profile blob: magic, algorithm, 3 reserved bytes, key id,
    Ed25519 signature (RFC 8032, pure)."""
    return (struct.pack("<IB3x", SIG_MAGIC, ALG_ED25519) + key_id(public_bytes(private_key))
            + private_key.sign(blob))


def block_from_fields(key_id_hex: str, signature_hex: str, origin: str) -> bytes:
    """The signature block of a signed profile file's `signature:` mapping."""
    if not re.fullmatch(r"[0-9a-fA-F]{16}", str(key_id_hex)) or not re.fullmatch(r"[0-9a-fA-F]{128}",
                                                                                   str(signature_hex)):
        raise InputError(f"{origin}: `signature` needs key_id (16 hex digits) and value (128 hex digits)")
    return struct.pack("<IB3x", SIG_MAGIC, ALG_ED25519) + bytes.fromhex(key_id_hex) + bytes.fromhex(signature_hex)


def fields(sig_block: bytes) -> dict[str, str]:
    """What a signed profile file stores under `signature:`."""
    return {"algorithm": "ed25519", "key_id": sig_block[8:16].hex(), "value": sig_block[16:].hex()}
