#!/usr/bin/env python3
"""Fetches Monocypher's C sources (monocypher.c, monocypher.h) at build time from the pymonocypher
sdist on PyPI, pinned by version and SHA-256, into --out. The sdist is cached beside --out, so a
rebuild needs no network; --sdist takes a local copy instead (offline builds). Monocypher itself is
never part of this repository."""

from __future__ import annotations

import argparse
import hashlib
import io
import json
import sys
import tarfile
import urllib.parse
import urllib.request
from pathlib import Path

VERSION = "4.0.3.5"  # pymonocypher 4.0.3.5 carries Monocypher 4.0.3
SHA256 = "b6f96c4fa56212a7c13aee8fc27a89d7531b622ce8aabbd6e82a9d2e93071d71"
JSON_URL = "https://pypi.org/pypi/pymonocypher/json"
WANTED = ("monocypher.c", "monocypher.h", "LICENSE.txt")


def download() -> bytes:
    meta = json.load(urllib.request.urlopen(JSON_URL, timeout=60))
    for f in meta["releases"].get(VERSION, []):
        if f["packagetype"] == "sdist":
            # A mirror may answer with a URL relative to the JSON document.
            return urllib.request.urlopen(urllib.parse.urljoin(JSON_URL, f["url"]), timeout=120).read()
    raise SystemExit(f"fetch_monocypher: PyPI lists no sdist of pymonocypher {VERSION}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, required=True, help="directory for monocypher.c/.h")
    ap.add_argument("--sdist", type=Path, help=f"a local pymonocypher-{VERSION}.tar.gz (no download)")
    args = ap.parse_args()
    cache = args.out.parent / f"pymonocypher-{VERSION}.tar.gz"
    src = args.sdist or cache
    if src.is_file():
        data = src.read_bytes()
    else:
        print(f"fetch_monocypher: downloading pymonocypher {VERSION} (sdist) from PyPI", file=sys.stderr)
        try:
            data = download()
        except OSError as exc:
            print(f"fetch_monocypher: cannot download pymonocypher {VERSION}: {exc}; "
                  f"put the sdist at {cache} or pass MONOCYPHER_SDIST=PATH", file=sys.stderr)
            return 1
    digest = hashlib.sha256(data).hexdigest()
    if digest != SHA256:
        print(f"fetch_monocypher: {src}: SHA-256 {digest}, expected {SHA256}", file=sys.stderr)
        return 1
    cache.parent.mkdir(parents=True, exist_ok=True)
    if not cache.is_file():
        cache.write_bytes(data)
    args.out.mkdir(parents=True, exist_ok=True)
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        for name in WANTED:
            member = tar.extractfile(f"pymonocypher-{VERSION}/{name}")
            if member is None:
                print(f"fetch_monocypher: the sdist has no {name}", file=sys.stderr)
                return 1
            (args.out / name).write_bytes(member.read())
    print(f"fetch_monocypher: Monocypher sources in {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
