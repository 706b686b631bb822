"""JSON with line numbers, through the public ``json.loads`` only (see :mod:`ceilnav.routemap`)."""

from __future__ import annotations

import json

from ._base import MapError

# -- JSON with line numbers ------------------------------------------------------------
#: Largest map file read (bytes). A hand-written map of 36 landmarks is < 10 kB;
#: the cap keeps ``--map /dev/zero`` (or a wrong, huge file) from being read forever.
MAX_MAP_BYTES = 1 << 20
#: Deepest nesting of JSON arrays and objects accepted (the format needs 3; notes
#: may nest a little). Checked by a linear scan before parsing, so no recursion limit.
MAX_NESTING = 32


class _LDict(dict):
    """A JSON object that remembers the line it started on."""

    line: int | None = None


class _LList(list):
    """A JSON array that remembers the line it started on."""

    line: int | None = None


def _scan_containers(text: str, source: str) -> tuple[list[int], list[int]]:
    """Lines of every ``{``/``[`` in the order they open and of every ``{`` in the order it closes.

    A linear scan that skips strings (with their escapes); it also bounds the
    nesting depth (:data:`MAX_NESTING`). Malformed text is left to ``json``,
    which reports line and column.
    """
    opened: list[int] = []
    closed_objects: list[int] = []
    stack: list[tuple[str, int]] = []
    line = 1
    i, n = 0, len(text)
    while i < n:
        ch = text[i]
        if ch == "\n":
            line += 1
        elif ch == '"':
            i += 1
            while i < n and text[i] != '"':
                if text[i] == "\\":
                    i += 1
                elif text[i] == "\n":
                    line += 1
                i += 1
        elif ch in "{[":
            if len(stack) >= MAX_NESTING:
                raise MapError(
                    f"{source}, line {line}: JSON nested more than {MAX_NESTING} levels deep; "
                    f"a route map needs 3"
                )
            stack.append((ch, line))
            opened.append(line)
        elif ch in "}]" and stack:
            kind, start = stack.pop()
            if kind == "{":
                closed_objects.append(start)
        i += 1
    return opened, closed_objects


def _parse_int(digits: str):
    """JSON integers; one too long for a float becomes inf (refused as not finite later)."""
    return int(digits) if len(digits) <= 20 else float(digits)


def _parse_json(text: str, source: str):
    """Parse JSON text into :class:`_LDict`/:class:`_LList` that carry their line numbers.

    Uses only the public ``json.loads`` (with ``object_pairs_hook``, which also
    refuses duplicate keys); the lines come from :func:`_scan_containers`:
    ``json`` builds objects in the order they close, and a pre-order walk of the
    result meets containers in the order they open.
    """
    opened, closed_objects = _scan_containers(text, source)
    closing = iter(closed_objects)

    def pairs_hook(pairs):
        line = next(closing, None)
        out = _LDict()
        for key, value in pairs:
            if key in out:
                raise MapError(f"{source}, line {line}: key {key!r} appears twice in one object")
            out[key] = value
        return out

    try:
        data = json.loads(text, object_pairs_hook=pairs_hook, parse_int=_parse_int)
    except json.JSONDecodeError as exc:
        raise MapError(
            f"{source}, line {exc.lineno}, column {exc.colno}: malformed JSON: {exc.msg}"
        ) from None
    except (ValueError, RecursionError) as exc:  # e.g. a float literal out of range
        raise MapError(f"{source}: malformed JSON: {exc}") from None
    starts = iter(opened)

    def tag(value):
        if isinstance(value, dict):
            out = _LDict(value) if not isinstance(value, _LDict) else value
            out.line = next(starts, None)
            for k, v in list(out.items()):
                out[k] = tag(v)
            return out
        if isinstance(value, list):
            out = _LList(value)
            out.line = next(starts, None)
            out[:] = [tag(v) for v in out]
            return out
        return value

    return tag(data)


def _plain(value):
    """Copy parsed JSON into plain dicts and lists (dropping line bookkeeping)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_plain(v) for v in value]
    return value
