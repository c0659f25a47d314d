"""Write docs/architecture.md's table of the master's layers from ``ehsm.layers`` (and the modules on disk).

    python tools/layer_table.py          # rewrite the block between the markers
    python tools/layer_table.py --check  # exit 1 if the block is not current (tests/master/test_layers.py checks it)
"""
from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "architecture.md"
BEGIN, END = "<!-- tools/layer_table.py: begin -->", "<!-- tools/layer_table.py: end -->"


def _modules(member: str) -> list[Path]:
    path = ROOT / member.replace(".", "/")
    return sorted(path.rglob("*.py")) if path.is_dir() else [path.with_suffix(".py")]


def block() -> str:
    """The generated table, markers included."""
    sys.path.insert(0, str(ROOT))
    from ehsm.layers import LAYERS

    rows = ["| layer | group | modules | holds | may import |", "|---|---|---|---|---|"]
    below: list[str] = []
    for k, layer in enumerate(LAYERS):
        for name, members, holds in layer:
            files = [f for m in members for f in _modules(m)]
            shown = ", ".join(f"`{m}`" + ("/" if (ROOT / m.replace(".", "/")).is_dir() else "") for m in members)
            rows.append(f"| {k} | {name} | {shown} ({len(files)}) | {holds} | "
                        f"{', '.join(below) if below else 'nothing of ehsm'} |")
        below += [g[0] for g in layer]
    return "\n".join([BEGIN, *rows, END])


def updated(text: str) -> str:
    head, rest = text.split(BEGIN, 1)
    return head + block() + rest.split(END, 1)[1]


def main(argv: list[str]) -> int:
    text = DOC.read_text()
    new = updated(text)
    if "--check" in argv:
        return int(new != text)
    DOC.write_text(new)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
