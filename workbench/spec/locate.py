"""Line numbers of the items of a TOML text (``tomllib`` gives none).

:class:`Locator` scans the text once, the way a TOML parser reads it, and records the line
where every item starts: table headers (``[components.shaft]``, ``[[x]]``), keys (bare,
quoted and dotted: ``shaft.c = 1`` inside ``[components]`` is ``components.shaft.c``), the
keys of inline tables (``shaft = { type = "SpringDamper", c = 5 }``) and the elements of
arrays (``connections[2]``, on whichever line each element starts). An item's path is a
tuple of keys and array indices; :meth:`Locator.line` falls back to the nearest enclosing
item that was recorded, so a message about a nested value still points at its table.

The scanner assumes a text that ``tomllib`` has parsed (it does not report syntax errors;
that is tomllib's job).
"""

from __future__ import annotations

import bisect
import re

Path = tuple[str | int, ...]

_BARE = re.compile(r"[A-Za-z0-9_-]+")
_SCALAR_END = set(",]}\n#")


def item_text(path: Path) -> str:
    """A path as a TOML-ish name: ``components.shaft.c``, ``connections[2]``, ``params."sun.J"``."""
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            seg = part if _BARE.fullmatch(part) else '"' + part.replace('"', '\\"') + '"'
            out += ("." if out else "") + seg
    return out


class Locator:
    """Line (1-based) of every table, key and array element of a TOML text (module docstring)."""

    def __init__(self, text: str):
        self.text = text
        self.lines: dict[Path, int] = {}
        self._starts = [0] + [m.end() for m in re.finditer("\n", text)]
        self._scan()

    def line(self, path) -> int:
        """The line of ``path``, or of its nearest recorded ancestor (1 if none)."""
        p = tuple(path)
        while p:
            if p in self.lines:
                return self.lines[p]
            p = p[:-1]
        return 1

    def has(self, path) -> bool:
        return tuple(path) in self.lines

    # ---------------------------------------------------------------- scanner
    def _line_at(self, pos: int) -> int:
        return bisect.bisect_right(self._starts, pos)

    def _record(self, path: Path, pos: int) -> None:
        line = self._line_at(pos)
        for k in range(1, len(path) + 1):
            self.lines.setdefault(path[:k], line)

    def _skip(self, i: int, newlines: bool) -> int:
        t, n = self.text, len(self.text)
        while i < n:
            c = t[i]
            if c in " \t\r" or (newlines and c == "\n"):
                i += 1
            elif c == "#":
                while i < n and t[i] != "\n":
                    i += 1
            else:
                break
        return i

    def _scan(self) -> None:
        t, n = self.text, len(self.text)
        table: Path = ()
        aot: dict[Path, int] = {}
        i = 0
        while i < n:
            i = self._skip(i, True)
            if i >= n:
                break
            start = i
            if t.startswith("[[", i):
                key, i = self._key(i + 2)
                i = self._skip(i, False) + 2
                idx = aot.get(key, -1) + 1
                aot[key] = idx
                table = (*key, idx)
                self._record(table, start)
            elif t[i] == "[":
                key, i = self._key(i + 1)
                i = self._skip(i, False) + 1
                table = key
                self._record(table, start)
            else:
                key, i = self._key(i)
                i = self._skip(i, False)
                i += 1  # '='
                self._record((*table, *key), start)
                i = self._value(i, (*table, *key))
            while i < n and t[i] != "\n":  # the rest of the line: a comment
                i += 1

    def _key(self, i: int) -> tuple[Path, int]:
        t = self.text
        parts: list[str] = []
        while True:
            i = self._skip(i, False)
            if t[i] == '"':
                j, s = i + 1, []
                while t[j] != '"':
                    if t[j] == "\\":
                        s.append(t[j : j + 2])
                        j += 2
                    else:
                        s.append(t[j])
                        j += 1
                raw = "".join(s)
                parts.append(raw.encode().decode("unicode_escape") if "\\" in raw else raw)
                i = j + 1
            elif t[i] == "'":
                j = t.index("'", i + 1)
                parts.append(t[i + 1 : j])
                i = j + 1
            else:
                m = _BARE.match(t, i)
                if not m:
                    break
                parts.append(m.group(0))
                i = m.end()
            i = self._skip(i, False)
            if i < len(t) and t[i] == ".":
                i += 1
                continue
            break
        return tuple(parts), i

    def _string_end(self, i: int) -> int:
        t = self.text
        for q in ('"""', "'''"):
            if t.startswith(q, i):
                j = i + 3
                while True:
                    k = t.index(q, j)
                    if q == '"""' and _escaped(t, k):
                        j = k + 1
                        continue
                    while t.startswith(q[0], k + 3):  # up to two quotes may close the content
                        k += 1
                    return k + 3
        q = t[i]
        j = i + 1
        while t[j] != q:
            j += 2 if (q == '"' and t[j] == "\\") else 1
        return j + 1

    def _value(self, i: int, path: Path) -> int:
        t, n = self.text, len(self.text)
        i = self._skip(i, False)
        if i >= n:
            return i
        c = t[i]
        if c in "\"'":
            return self._string_end(i)
        if c == "[":
            i, idx = i + 1, 0
            while True:
                i = self._skip(i, True)
                if t[i] == "]":
                    return i + 1
                self._record((*path, idx), i)
                i = self._value(i, (*path, idx))
                i = self._skip(i, True)
                if t[i] == ",":
                    i += 1
                    idx += 1
        if c == "{":
            i += 1
            while True:
                i = self._skip(i, False)
                if t[i] == "}":
                    return i + 1
                if t[i] == ",":
                    i += 1
                    continue
                start = i
                key, i = self._key(i)
                i = self._skip(i, False) + 1  # '='
                self._record((*path, *key), start)
                i = self._value(i, (*path, *key))
        while i < n and t[i] not in _SCALAR_END:
            i += 1
        return i


def _escaped(t: str, k: int) -> bool:
    """Whether the character at ``k`` is escaped by an odd number of backslashes."""
    b = 0
    while k - b - 1 >= 0 and t[k - b - 1] == "\\":
        b += 1
    return b % 2 == 1
