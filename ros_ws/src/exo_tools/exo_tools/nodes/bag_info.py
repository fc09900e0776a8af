"""``bag_info``: print a bag's topics, types, message counts, QoS and duration.

    bag_info <bag>              summary (exit 4 for a damaged or missing bag)
    bag_info <bag> --recover    rebuild a bag whose recorder was killed (same as ``bag_recover <bag>``)
    bag_recover <bag> [--output <new bag>]
"""

from __future__ import annotations

import argparse
import sys

from exo_tools.core.bag import BagError, bag_summary, recover_bag


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="bag_info", description="Summary of a rosbag2 bag (MCAP).")
    ap.add_argument("bag", help="bag directory (metadata.yaml + .mcap)")
    ap.add_argument("--recover", action="store_true", help="rebuild metadata.yaml and the .mcap index from the "
                    "intact part of a truncated .mcap (recorder killed)")
    ap.add_argument("--output", default=None, help="with --recover: write the repaired bag here instead of in place")
    ns = ap.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        if ns.recover:
            print(recover_bag(ns.bag, ns.output).format())
            print(bag_summary(ns.output or ns.bag).format())
        else:
            print(bag_summary(ns.bag).format())
    except BagError as exc:
        print(f"[bag_info] error: {exc}", file=sys.stderr)
        return 4
    return 0


def recover_main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if any(a in ("-h", "--help") for a in argv):
        print("usage: bag_recover <bag> [--output <new bag>]\n\nRebuild a bag (complete .mcap + metadata.yaml) "
              "from the intact part of a truncated .mcap, e.g. after the recorder was killed. In place, the "
              "original .mcap is kept as <name>.mcap.truncated.")
        return 0
    return main([*argv, "--recover"])


def cli() -> None:
    sys.exit(main())


def recover_cli() -> None:
    sys.exit(recover_main())


if __name__ == "__main__":
    cli()
