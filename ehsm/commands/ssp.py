"""``ehsm export-ssp SCENARIO -o dist/NAME.ssp``: a scenario as an SSP 1.0 package (docs/ssp.md).

Exit status: 0 written (what other tools cannot see of the scenario is listed as warnings), 2 the scenario is
invalid or cannot be exported (nothing written), 1 the package could not be written.
"""
from __future__ import annotations

import sys


def add_arguments(parser) -> None:
    parser.add_argument("scenario", help="scenario file (TOML), see scenarios/README.md")
    parser.add_argument("-o", "--output", metavar="NAME.ssp", required=True,
                        help="package to write (its stem names the system and the parameter set)")
    parser.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                        help="override a scenario key before exporting, as for ehsm run")


def run(args) -> int:
    from ehsm.commands.run import parse_overrides
    from ehsm.errors import EhsmError, ScenarioError
    from ehsm.ssp.export import export_ssp

    try:
        labels = {}
        overrides = parse_overrides(args.set, labels)
        result = export_ssp(args.scenario, args.output, overrides, labels)
    except ScenarioError as exc:
        print(f"ehsm export-ssp: cannot export\n{exc}", file=sys.stderr)
        return 2
    except (EhsmError, OSError) as exc:
        print(f"ehsm export-ssp: {exc}", file=sys.stderr)
        return 1
    for w in result.warnings:
        print(f"warning: {w}", file=sys.stderr)
    print(f"wrote {result.path}: {len(result.resources)} components, {len(set(result.resources.values()))} FMUs, "
          f"{result.parameters} parameter values (valid SSP 1.0)")
    return 0
