"""``splice ops``: list the registered edit operations and their parameters."""

from __future__ import annotations

import argparse
import json

from splice_core.plugins import PluginRegistry


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("ops", help="list registered edit operations and their parameters")
    parser.add_argument("--json", action="store_true", help="print machine-readable JSON")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    registry = PluginRegistry()
    rows = [
        {
            "name": name,
            "summary": op_class.summary,
            "plugin": registry.op_owners[name],
            "params": op_class.describe(),
        }
        for name, op_class in sorted(registry.ops.items())
    ]
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    for row in rows:
        print(f"{row['name']}  ({row['plugin']}) - {row['summary']}")
        for param in row["params"]:
            default = "required" if param["required"] else f"default {json.dumps(param['default'])}"
            print(f"    {param['name']:<11} {param['type']:<7} {default:<24} {param['help']}")
    return 0
