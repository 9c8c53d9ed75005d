"""``btc keys DIR``: make the swarm's CURVE key pair for authenticated migration.

Writes ``DIR/swarm.key`` (public) and ``DIR/swarm.key_secret`` (private to its owner);
copy the folder to every machine of the swarm and give ``--keys DIR`` to every
``btc evolve --bind`` and ``btc island``. A process without the secret key can then
neither send migrants nor pose as a peer. An existing pair is never replaced.
"""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("dir", metavar="DIR", help="folder for the key pair (created if needed)")


def run(args: argparse.Namespace) -> int:
    from btlang.evolution.transport import make_keys

    secret = make_keys(args.dir)
    print(f"wrote {secret.with_suffix('.key')} and {secret} (keep it private); copy {args.dir} to every "
          f"machine of the swarm and give --keys {args.dir} to each btc evolve --bind and btc island")
    return 0
