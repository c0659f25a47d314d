"""Where a scenario key is written in its TOML file: the line a problem of ``ehsm run`` and a finding of ``ehsm
validate`` name (:class:`~ehsm.errors.Problem`).

The file is scanned line by line: table headers (``[a.b]``, the k-th ``[[a]]`` is ``a[k]``), assignments (``x =``,
dotted ``x.y =``), the keys of a one-line inline table (``parameters = { Kp = 1 }``) and the elements of an array
written one per line (``bonds = [`` then an element on each line is ``bonds[k]``). A key not written in the file
(a default, an inline table's element spread over lines) takes the line of the nearest enclosing key that is.
"""
from __future__ import annotations

import re
from pathlib import Path

_HEADER = re.compile(r"^\s*(\[\[?)\s*([^\[\]#]+?)\s*\]\]?\s*(#.*)?$")
_ASSIGN = re.compile(r"^\s*((?:[A-Za-z0-9_\-]+|\"[^\"]*\")(?:\s*\.\s*(?:[A-Za-z0-9_\-]+|\"[^\"]*\"))*)\s*=\s*(.*)$")
_INLINE_KEY = re.compile(r"[{,]\s*([A-Za-z0-9_\-]+|\"[^\"]*\")\s*=")


def _dotted(text: str) -> str:
    return ".".join(p.strip().strip('"') for p in re.split(r"\s*\.\s*(?=(?:[^\"]*\"[^\"]*\")*[^\"]*$)", text.strip()))


def key_lines(lines: list[str]) -> dict[str, int]:
    """Every key the file writes -> its line (1-based; the first occurrence)."""
    found: dict[str, int] = {}
    table, counts = "", {}
    in_string, array, element = None, None, 0
    for n, text in enumerate(lines, start=1):
        if in_string is not None:
            if text.count(in_string) % 2:
                in_string = None
            continue
        if array is not None:
            body = text.split("#", 1)[0].strip()
            if body.startswith("]"):
                array = None
            elif body:
                found.setdefault(f"{array}[{element}]", n)
                element += 1
                bare = re.sub(r'"[^"]*"|\'[^\']*\'', "", body)
                if bare.count("]") > bare.count("["):
                    array = None
            continue
        header = _HEADER.match(text)
        if header:
            name = _dotted(header.group(2))
            if header.group(1) == "[[":
                k = counts.get(name, 0)
                counts[name] = k + 1
                name = f"{name}[{k}]"
            table = name
            found.setdefault(table, n)
            continue
        m = _ASSIGN.match(text)
        if not m:
            continue
        key = f"{table}.{_dotted(m.group(1))}" if table else _dotted(m.group(1))
        found.setdefault(key, n)
        value = m.group(2).split("#", 1)[0].strip() if not m.group(2).lstrip().startswith(("'", '"')) \
            else m.group(2).strip()
        for quote in ('"""', "'''"):
            if value.count(quote) % 2:
                in_string = quote
        if value.startswith("{"):
            for sub in _INLINE_KEY.findall(value):
                found.setdefault(f"{key}.{sub.strip(chr(34))}", n)
        elif value == "[":
            array, element = key, 0
    return found


def key_line(key: str | None, lines: list[str], found: dict[str, int] | None = None) -> int | None:
    """The line of ``key`` (``experiment.step``, ``connections[2].from``), or of its nearest enclosing key written
    in the file; None when neither is."""
    if not key or key == "-":
        return None
    found = key_lines(lines) if found is None else found
    while key:
        if key in found:
            return found[key]
        cut = max(key.rfind("."), key.rfind("[") if key.endswith("]") else -1)
        key = key[:cut] if cut > 0 else ""
    return None


def file_lines(path: str | Path) -> list[str]:
    """The lines of a scenario file ([] when it cannot be read)."""
    try:
        return Path(path).read_text("utf-8", "replace").splitlines()
    except OSError:
        return []
