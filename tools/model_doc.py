"""Render the parameter and port tables of every subsystem into docs/model.md (between generated markers).

``python tools/model_doc.py`` rewrites the tables; ``python tools/model_doc.py --check`` exits 1 when the
document is out of date with the declarations (the test suite runs the check).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ehsm_physics.catalog import SUBSYSTEMS, subsystem_class

BEGIN = "<!-- BEGIN GENERATED TABLES (python tools/model_doc.py) -->"
END = "<!-- END GENERATED TABLES -->"
DOC = Path(__file__).resolve().parents[1] / "docs" / "model.md"


def _table(header: tuple[str, ...], rows: list[tuple[str, ...]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r.replace("|", "/") for r in row) + " |" for row in rows]
    return lines


def render() -> str:
    out = [BEGIN, ""]
    for name in SUBSYSTEMS:
        cls = subsystem_class(name)
        out += [f"### {name} (`{cls.__module__}.{cls.__name__}`)", "", "Parameters:", ""]
        out += _table(("name", "value", "unit", "allowed", "provenance", "description"), cls.parameters.table())
        for title, variables in (("Inputs", cls.inputs), ("Outputs", cls.outputs), ("States", cls.states)):
            if variables:
                out += ["", f"{title}:", ""]
                out += _table(("name", "unit", "description"), [(v.name, v.unit, v.description) for v in variables])
        out.append("")
    out.append(END)
    return "\n".join(out)


def updated(text: str) -> str:
    block = render()
    if BEGIN in text and END in text:
        head, rest = text.split(BEGIN, 1)
        _, tail = rest.split(END, 1)
        return head + block + tail
    return text.rstrip("\n") + "\n\n## Parameters\n\n" + block + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if docs/model.md is out of date")
    args = parser.parse_args(argv)
    text = DOC.read_text()
    new = updated(text)
    if args.check:
        if new != text:
            print(f"{DOC} is out of date: run python tools/model_doc.py", file=sys.stderr)
            return 1
        return 0
    DOC.write_text(new)
    return 0


if __name__ == "__main__":
    sys.exit(main())
