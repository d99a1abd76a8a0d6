"""The mutations of a YAML file (:func:`mutants`, a hypothesis strategy): structural ones of
the parsed data (keys deleted, duplicated or renamed, values swapped for other types,
out-of-range, NaN/inf, huge or empty values, lists made shorter or longer, deep nesting,
unknown kinds, dangling references, include cycles) and damage to the text (truncation,
broken indentation, stray YAML syntax, non-UTF-8 bytes)."""
from __future__ import annotations

import copy
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import yaml
from hypothesis import strategies as st

#: keys whose values name other files (references to break)
REFERENCE_KEYS = ("scene", "robot", "model", "tactile", "force_torque", "urdf", "include",
                  "skill", "mesh", "file", "path", "sensor")


@dataclass(frozen=True)
class Mutant:
    """A mutated file: its bytes, what was done to it, and sibling files to write next to it."""

    source: Path
    content: bytes
    ops: tuple[str, ...]
    extra_files: tuple[tuple[str, bytes], ...] = ()


def _paths(data: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path to a value inside ``data`` (mapping keys and list indices)."""
    out: list[tuple] = []
    if isinstance(data, dict):
        for k, v in data.items():
            out.append(prefix + (k,))
            out.extend(_paths(v, prefix + (k,)))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            out.append(prefix + (i,))
            out.extend(_paths(v, prefix + (i,)))
    return out


def _get(data: Any, path: tuple) -> Any:
    for p in path:
        data = data[p]
    return data


def _deep(depth: int, leaf: Any, as_list: bool) -> Any:
    v = leaf
    for _ in range(depth):
        v = [v] if as_list else {"a": v}
    return v


#: values a field should not accept (or must handle): other types, edge numbers, odd strings
_ODD_VALUES: tuple[Any, ...] = (
    None, "", " ", "x", "not a number", True, False, 0, -1, 1, 0.0, -0.0, -1e-9, 1e-300,
    1e308, -1e308, 1e400, float("nan"), float("inf"), float("-inf"), 2 ** 64, -(2 ** 63) - 1,
    10 ** 30, 10 ** 400, [], {}, [1, 2], [1, 2, 3, 4, 5, 6, 7], {"a": 1}, [None], [float("nan")] * 3,
    ["x", "y", "z"], "a" * 5000, "../../etc/passwd", "nonexistent_name", "/no/such/file.yaml",
    "\u00e9\u4e2d\U0001f600", "a\nb", "{{", "$(rm -rf /)",
)


def _odd_value(draw: Callable, original: Any) -> Any:
    choice = draw(st.integers(0, 9))
    if choice <= 5:
        # a copy: later mutations of the same mutant change lists and mappings in place, and
        # a changed _ODD_VALUES would make hypothesis' replay draw differently (flaky strategy)
        return copy.deepcopy(draw(st.sampled_from(_ODD_VALUES)))
    if choice == 6 and isinstance(original, (int, float)) and not isinstance(original, bool):
        factor = draw(st.sampled_from([-1, 0, 1e-12, 1e6, 1e12, 1e300, -1e300]))
        try:
            return original * factor
        except OverflowError:
            return float("inf")
    if choice == 7 and isinstance(original, list):
        n = draw(st.integers(0, len(original) + 3))
        return (original * 3 + [0] * 3)[:n]
    if choice == 8:
        return _deep(draw(st.sampled_from([5, 50, 300])), original, draw(st.booleans()))
    return draw(st.one_of(st.integers(), st.floats(), st.text(max_size=20), st.booleans(), st.none()))


def _rename(draw: Callable, key: Any) -> Any:
    k = str(key)
    how = draw(st.integers(0, 5))
    if how == 0:
        return k + "s"
    if how == 1:
        return k[:-1] if len(k) > 1 else k + k
    if how == 2:
        return k.upper()
    if how == 3:
        return k.replace("_", "-") if "_" in k else "_" + k
    if how == 4:
        return draw(st.text(st.characters(codec="utf-8", exclude_categories=["Cs"]), min_size=1, max_size=8))
    return draw(st.sampled_from([1, 2.5, True, "kind", "name", "tree", "params", "description"]))


def _structural(draw: Callable, data: Any, ops: list[str]) -> Any:
    """One mutation of the parsed data (data is changed in place where possible)."""
    paths = _paths(data)
    op = draw(st.sampled_from(["delete", "retype", "retype", "rename", "list_len", "kind",
                               "reference", "nest", "root"]))
    if op == "root" or not paths:
        ops.append("root")
        return draw(st.sampled_from([None, [], "text", 42, [data], {"kind": data}]))
    if op == "kind" and isinstance(data, dict):
        new = draw(st.sampled_from(["robot", "sensor", "scene", "object", "skill", "plan",
                                    "subtree", "robto", "", None, 7, ["plan"]]))
        ops.append(f"kind={new!r}")
        data["kind"] = new
        return data
    if op == "reference":
        refs = [p for p in paths if isinstance(p[-1], str) and p[-1] in REFERENCE_KEYS]
        if refs:
            p = draw(st.sampled_from(refs))
            new = draw(st.sampled_from(["no_such_thing", "missing/file.yaml", "/nonexistent.yaml",
                                        "pybullet_data:nope.urdf", "", "."]))
            _get(data, p[:-1])[p[-1]] = new
            ops.append(f"reference {p}={new!r}")
            return data
    if op == "list_len":
        lists = [p for p in paths if isinstance(_get(data, p), list)]
        if lists:
            p = draw(st.sampled_from(lists))
            lst = _get(data, p)
            if lst and draw(st.booleans()):
                del lst[draw(st.integers(0, len(lst) - 1))]
                ops.append(f"shorten {p}")
            else:
                lst.append(draw(st.sampled_from([lst[0] if lst else 0, 0, "x", None, {}])))
                ops.append(f"lengthen {p}")
            return data
    p = draw(st.sampled_from(paths))
    parent = _get(data, p[:-1])
    key = p[-1]
    if op == "delete":
        del parent[key]
        ops.append(f"delete {p}")
    elif op == "rename" and isinstance(parent, dict):
        new = _rename(draw, key)
        if new not in parent:
            parent[new] = parent.pop(key)
        ops.append(f"rename {p}->{new!r}")
    elif op == "nest":
        parent[key] = _deep(draw(st.sampled_from([3, 40, 200])), parent[key], draw(st.booleans()))
        ops.append(f"nest {p}")
    else:
        parent[key] = _odd_value(draw, parent[key])
        ops.append(f"retype {p}" + (" (nonfinite)" if _has_nonfinite(parent[key]) else ""))
    return data


def _has_nonfinite(v: Any) -> bool:
    if isinstance(v, float):
        return v != v or v in (float("inf"), float("-inf"))
    if isinstance(v, list):
        return any(_has_nonfinite(x) for x in v)
    if isinstance(v, dict):
        return any(_has_nonfinite(x) for x in v.values())
    return False


def _adds_nonfinite(m: Mutant) -> bool:
    """Whether a structural mutation put a NaN or an infinity into a value of the file."""
    return any(op.endswith("(nonfinite)") for op in m.ops)


_KEY_LINE = re.compile(r"^(\s*)([A-Za-z_][\w-]*):", re.M)


def _textual(draw: Callable, text: str, ops: list[str]) -> str | bytes:
    """One mutation of the text (or its bytes)."""
    lines = text.splitlines(keepends=True) or [""]
    op = draw(st.sampled_from(["truncate", "indent", "dedent", "delete_line", "dup_key", "syntax",
                               "bytes", "tab", "bom", "crlf", "huge_int", "alias", "swap_lines"]))
    i = draw(st.integers(0, len(lines) - 1))
    ops.append(f"text:{op}@{i + 1}")
    if op == "truncate":
        return text[: draw(st.integers(0, max(0, len(text) - 1)))]
    if op == "indent":
        lines[i] = " " * draw(st.integers(1, 5)) + lines[i]
    elif op == "dedent":
        lines[i] = lines[i].lstrip(" ")
    elif op == "delete_line":
        del lines[i]
    elif op == "swap_lines" and len(lines) > 1:
        j = draw(st.integers(0, len(lines) - 1))
        lines[i], lines[j] = lines[j], lines[i]
    elif op == "dup_key":
        keyed = [k for k, ln in enumerate(lines) if _KEY_LINE.match(ln)]
        if keyed:
            k = draw(st.sampled_from(keyed))
            lines.insert(k + 1, lines[k] if lines[k].endswith("\n") else lines[k] + "\n")
    elif op == "syntax":
        junk = draw(st.sampled_from([": :", "[", "]", "{", "}", "&a", "*undefined", "!!python/object:os.system",
                                     "!!binary zz", "? ", "- ", "%YAML 9.9\n", "---\n", "...\n", "'", '"',
                                     "!!set {a, b}", "!!timestamp 2001-12-14", "!!timestamp ", "!!bool ", "!!int ",
                                     "!!float ", "!!null ", "!!str ", "!!map ", "!!seq ", "<<: 3", "@", "`", "|"]))
        pos = draw(st.integers(0, len(lines[i])))
        lines[i] = lines[i][:pos] + junk + lines[i][pos:]
    elif op == "bytes":
        raw = text.encode("utf-8")
        pos = draw(st.integers(0, len(raw)))
        junk = draw(st.sampled_from([b"\xff", b"\xfe\xff", b"\x80\x81", b"\xc3\x28", b"\x00", b"\xed\xa0\x80"]))
        return raw[:pos] + junk + raw[pos:]
    elif op == "tab":
        lines[i] = "\t" + lines[i].lstrip(" ")
    elif op == "bom":
        return "\ufeff" + text
    elif op == "crlf":
        return text.replace("\n", "\r\n")
    elif op == "huge_int":
        nums = [m for m in re.finditer(r"(?<![\w.])\d+(\.\d+)?(?![\w.])", text)
                if "#" not in text[text.rfind("\n", 0, m.start()) + 1: m.start()]]  # not in comments
        if nums:
            m = draw(st.sampled_from(nums))
            big = draw(st.sampled_from(["9" * 5000, "1e999", "-1e999", "0x" + "f" * 40, "1" + "0" * 400 + ".5"]))
            return text[: m.start()] + big + text[m.end():]
    elif op == "alias":
        # an alias bomb (exponential expansion) or a recursive alias
        if draw(st.booleans()):
            bomb = "bomb_a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
                f"bomb_{chr(98 + k)}: &{chr(98 + k)} [{', '.join(['*' + chr(97 + k)] * 9)}]\n" for k in range(8))
        else:
            bomb = "loop: &r [*r]\n"
        lines.insert(i, bomb)
    return "".join(lines)


def _include_cycle(draw: Callable, data: Any, ops: list[str]) -> tuple[Any, list[tuple[str, bytes]]]:
    """Replace a tree node by an include of a subtree that (eventually) includes itself."""
    if not isinstance(data, dict) or "tree" not in data:
        return data, []
    self_loop = draw(st.booleans())
    if self_loop:
        extra = [("fuzz_cycle_a.yaml", b"kind: subtree\ntree:\n  include: fuzz_cycle_a\n")]
    else:
        extra = [("fuzz_cycle_a.yaml", b"kind: subtree\ntree:\n  include: fuzz_cycle_b\n"),
                 ("fuzz_cycle_b.yaml", b"kind: subtree\ntree:\n  sequence:\n    memory: true\n"
                                       b"    children:\n      - include: fuzz_cycle_a.yaml\n")]
    data["tree"] = {"include": "fuzz_cycle_a"}
    ops.append("include_cycle" + (" (self)" if self_loop else ""))
    return data, extra


@st.composite
def mutants(draw: Callable, source: Path) -> Mutant:
    """A hypothesis strategy of mutated versions of the YAML file ``source``."""
    text = Path(source).read_text(encoding="utf-8")
    ops: list[str] = []
    extra: list[tuple[str, bytes]] = []
    n_struct = draw(st.integers(0, 3))
    n_text = draw(st.integers(0 if n_struct else 1, 1))
    if n_struct:
        data = yaml.safe_load(text)
        for _ in range(n_struct):
            if draw(st.integers(0, 11)) == 0:
                data, extra = _include_cycle(draw, data, ops)
            else:
                data = _structural(draw, data, ops)
        try:
            text = yaml.safe_dump(data, sort_keys=False, allow_unicode=True, width=1 << 16)
        except (yaml.YAMLError, RecursionError, ValueError):  # unrepresentable: keep the text
            ops.append("(undumpable)")
    content: str | bytes = text
    for _ in range(n_text):
        content = _textual(draw, content if isinstance(content, str) else content.decode("utf-8", "replace"), ops)
    raw = content.encode("utf-8") if isinstance(content, str) else content
    return Mutant(Path(source), raw, tuple(ops), tuple(extra))
