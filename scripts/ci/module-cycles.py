#!/usr/bin/env python3
"""Fail if sibling modules under src/ import each other in a cycle.

Issue 10 asks for no import cycles between the files of a directory (src/learn/*.rs,
src/service/*.rs, ...): a cycle means the files cannot be read, tested or split one at a
time. rustc accepts cycles, so this script checks for them.

How: every `.rs` file under src/ is a module (`foo.rs` and `foo/mod.rs` both are module
`foo`; a `foo.rs` with a `foo/` directory is still one module, its children are below it).
In each file the script reads `use` declarations (nested `{...}` trees too) and every
`crate::...`, `super::...` and `self::...` path in the code, after dropping comments and
string literals. A path is resolved to the deepest module file it names; a name imported or
re-exported by a module (`pub use model::Model` in learn/mod.rs, so `super::Model` from
learn/train.rs) is followed to the module it comes from. A dependency of module A on
module B becomes an edge between the two siblings that contain them under their deepest
common parent (so src/service/http/route.rs using service::state is `http -> state` in
src/service). Cycles are the strongly connected components (Tarjan) of more than one node.

Tests may import anything, so `#[cfg(test)]` items (`mod tests { ... }` blocks, `use`s) and
files declared only under `#[cfg(test)]` (`mod testutil;`, `mod tests;`) are left out.

Usage: scripts/ci/module-cycles.py [--src DIR]    exit 0: no cycle; 1: cycles (printed)
       scripts/ci/module-cycles.py --edges        prints the whole sibling graph
       scripts/ci/module-cycles.py --self-test    checks the script on small fake trees

Python 3.11 standard library only.
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

Module = tuple[str, ...]  # ("service", "jobs"); () is the crate root (lib.rs and main.rs)

IDENT = r"[A-Za-z_][A-Za-z0-9_]*"
# A path starting at crate/super/self in code. `$crate` (macros) is left out: it means the
# crate root at the expansion site, which names no file dependency by itself.
PATH_RE = re.compile(rf"(?<![\w$])(?:crate|super|self)(?:\s*::\s*{IDENT})+")
USE_RE = re.compile(r"(?<![\w$])use\s+([^;]*);")
ITEM_RE = re.compile(
    rf"^\s*(?:pub(?:\s*\([^)]*\))?\s+)?(?:unsafe\s+|async\s+|const\s+|extern\s+\"[^\"]*\"\s+)*"
    rf"(?:struct|enum|union|trait|type|fn|const|static|mod)\s+({IDENT})"
    rf"|^\s*macro_rules!\s*({IDENT})",
    re.M,
)
CFG_TEST_RE = re.compile(r"#\s*\[\s*cfg\s*\(\s*test\s*\)\s*\]")
MOD_DECL_RE = re.compile(rf"(?:pub(?:\s*\([^)]*\))?\s+)?mod\s+({IDENT})\s*;")
CHAR_LIT_RE = re.compile(r"'(?:\\u\{[0-9A-Fa-f]+\}|\\x[0-9A-Fa-f]{2}|\\.|[^\\'\n])'")


def blank(text: str) -> str:
    """`text` with every character but newlines turned to a space (keeps line numbers)."""
    return re.sub(r"[^\n]", " ", text)


def strip_comments_and_strings(src: str) -> str:
    """Comments, string and char literals blanked out; lifetimes and code kept."""
    out: list[str] = []
    i, n = 0, len(src)
    while i < n:
        c = src[i]
        if src.startswith("//", i):
            j = src.find("\n", i)
            j = n if j < 0 else j
            out.append(blank(src[i:j]))
            i = j
        elif src.startswith("/*", i):
            depth, j = 1, i + 2
            while j < n and depth:
                if src.startswith("/*", j):
                    depth, j = depth + 1, j + 2
                elif src.startswith("*/", j):
                    depth, j = depth - 1, j + 2
                else:
                    j += 1
            out.append(blank(src[i:j]))
            i = j
        elif (m := re.compile(r'b?r(#*)"').match(src, i)) and (i == 0 or not _word(src[i - 1])):
            end = src.find('"' + m.group(1), m.end())
            j = n if end < 0 else end + 1 + len(m.group(1))
            out.append(blank(src[i:j]))
            i = j
        elif c == '"':
            j = i + 1
            while j < n and src[j] != '"':
                j += 2 if src[j] == "\\" else 1
            out.append(blank(src[i : j + 1]))
            i = j + 1
        elif c == "'" and (m := CHAR_LIT_RE.match(src, i)):
            out.append(blank(m.group(0)))
            i = m.end()
        else:
            out.append(c)
            i += 1
    return "".join(out)


def _word(c: str) -> bool:
    return c.isalnum() or c == "_"


def item_end(code: str, start: int) -> int:
    """End of the item starting at `start`: its `;`, or its `{...}` block if one comes first."""
    i, n = start, len(code)
    # Skip further attributes (`#[cfg(test)] #[allow(...)] mod tests {`).
    while True:
        while i < n and code[i].isspace():
            i += 1
        if code.startswith("#[", i) or code.startswith("#![", i):
            depth, i = 0, code.index("[", i)
            while i < n:
                depth += code[i] == "["
                depth -= code[i] == "]"
                i += 1
                if depth == 0:
                    break
        else:
            break
    depth = 0
    while i < n:
        ch = code[i]
        if ch == ";" and depth == 0:
            return i + 1
        if ch in "{([":
            depth += 1
        elif ch in "})]":
            depth -= 1
            if depth == 0 and ch == "}":
                return i + 1
        i += 1
    return n


def drop_cfg_test(code: str) -> tuple[str, list[str]]:
    """Blanks every `#[cfg(test)]` item; returns the code and the test-only `mod x;` names."""
    test_mods: list[str] = []
    while m := CFG_TEST_RE.search(code):
        end = item_end(code, m.end())
        item = code[m.end() : end]
        if d := MOD_DECL_RE.search(item):
            if item.strip().endswith(";"):
                test_mods.append(d.group(1))
        code = code[: m.start()] + blank(code[m.start() : end]) + code[end:]
    return code, test_mods


def expand_use_tree(tree: str) -> list[tuple[list[str], str | None]]:
    """`super::{a::{X, Y as Z}, self, b::*}` -> [(path, bound name)], name None for `*`."""
    tokens = re.findall(rf"{IDENT}|::|\{{|\}}|,|\*", tree)
    pos = 0

    def parse(prefix: list[str]) -> list[tuple[list[str], str | None]]:
        nonlocal pos
        path = list(prefix)
        while pos < len(tokens):
            tok = tokens[pos]
            if tok == "::":
                pos += 1
            elif tok == "{":
                pos += 1
                found: list[tuple[list[str], str | None]] = []
                while pos < len(tokens) and tokens[pos] != "}":
                    if tokens[pos] == ",":
                        pos += 1
                        continue
                    found += parse(path)
                pos += 1  # the `}`
                return found
            elif tok == "*":
                pos += 1
                return [(path, None)]
            elif tok in (",", "}"):
                break
            elif tok == "as":
                pos += 1
                alias = tokens[pos] if pos < len(tokens) else "_"
                pos += 1
                return [(path, alias)]
            else:
                path.append(tok)
                pos += 1
        if path and path[-1] == "self":  # `a::{self}` binds `a`
            path = path[:-1]
        return [(path, path[-1] if path else None)]

    found = []
    while pos < len(tokens):
        if tokens[pos] == ",":
            pos += 1
            continue
        found += parse([])
    return found


@dataclass
class Ref:
    path: list[str]
    line: int
    text: str


@dataclass
class ModFile:
    module: Module
    file: Path
    refs: list[Ref] = field(default_factory=list)
    # Names a `use` binds here (`use model::Model` binds Model), with the path they bind.
    bindings: dict[str, list[str]] = field(default_factory=dict)
    globs: list[list[str]] = field(default_factory=list)
    items: set[str] = field(default_factory=set)


def module_of(src: Path, file: Path) -> Module:
    rel = file.relative_to(src).with_suffix("")
    parts = rel.parts
    if parts[-1] == "mod":
        parts = parts[:-1]
    if len(parts) == 1 and parts[0] in ("lib", "main"):
        return ()
    return tuple(parts)


def parse_file(src: Path, file: Path) -> tuple[ModFile, list[str]]:
    code = strip_comments_and_strings(file.read_text(encoding="utf-8"))
    code, test_mods = drop_cfg_test(code)
    mf = ModFile(module_of(src, file), file)
    lines = code.split("\n")

    def line_of(offset: int) -> int:
        return code.count("\n", 0, offset) + 1

    def text_of(line: int) -> str:
        return " ".join(lines[line - 1].split())

    for m in USE_RE.finditer(code):
        line = line_of(m.start())
        for path, name in expand_use_tree(m.group(1)):
            if not path:
                continue
            mf.refs.append(Ref(path, line, text_of(line)))
            if name is None:
                mf.globs.append(path)
            elif name != "_":
                mf.bindings[name] = path
    code = USE_RE.sub(lambda m: blank(m.group(0)), code)
    for m in PATH_RE.finditer(code):
        path = re.split(r"\s*::\s*", m.group(0))
        line = line_of(m.start())
        mf.refs.append(Ref(path, line, text_of(line)))
    for m in ITEM_RE.finditer(code):
        mf.items.add(m.group(1) or m.group(2))
    return mf, test_mods


class Crate:
    def __init__(self, src: Path):
        self.src = src
        self.mods: dict[Module, ModFile] = {}
        self.files: dict[Module, list[ModFile]] = {}
        excluded: set[Module] = set()
        for file in sorted(src.rglob("*.rs")):
            mf, test_mods = parse_file(src, file)
            self.files.setdefault(mf.module, []).append(mf)
            excluded.update(mf.module + (name,) for name in test_mods)
        for module in list(self.files):
            if any(module[: len(e)] == e for e in excluded):
                del self.files[module]
        # lib.rs and main.rs are both the root: merge what they bind (rarely matters).
        for module, mfs in self.files.items():
            merged = ModFile(module, mfs[0].file)
            for mf in mfs:
                merged.refs += mf.refs
                merged.bindings.update(mf.bindings)
                merged.globs += mf.globs
                merged.items |= mf.items
            self.mods[module] = merged

    def resolve(self, here: Module, path: list[str], depth: int = 0) -> Module | None:
        """The module file `path` (written in module `here`) depends on; None if external."""
        if depth > 16:
            return None
        head, rest = path[0], path[1:]
        if head == "crate":
            base: Module = ()
        elif head == "self":
            base = here
        elif head == "super":
            base = here[:-1]
            while rest and rest[0] == "super":
                base, rest = base[:-1], rest[1:]
        elif here + (head,) in self.mods:  # 2018 paths: a child module by its bare name
            base, rest = here + (head,), rest
        elif head in self.mods.get(here, ModFile(here, Path())).bindings:
            bound = self.mods[here].bindings[head]
            if bound[0] not in ("crate", "self", "super") and here + (bound[0],) not in self.mods:
                return None
            target = self.resolve(here, bound, depth + 1)
            return target if not rest or target is None else self.resolve(target, ["self"] + rest, depth + 1)
        else:
            return None  # another crate (std, serde, routelore:: from the binary, ...)
        while rest and base + (rest[0],) in self.mods:
            base, rest = base + (rest[0],), rest[1:]
        if not rest or base not in self.mods:
            return base
        return self.follow(base, rest[0], depth)

    def follow(self, module: Module, name: str, depth: int) -> Module:
        """Where `name`, used as `module::name`, is defined: through `use`s and globs."""
        mf = self.mods[module]
        # A `use` first: `items` also holds method names from impl blocks (a cheap parse),
        # while a module cannot both import and define one name.
        if name in mf.bindings:
            target = self.resolve(module, mf.bindings[name], depth + 1)
            return module if target is None else target
        if name in mf.items:
            return module
        for glob in mf.globs:
            target = self.resolve(module, glob, depth + 1)
            if target is not None and target != module and target in self.mods:
                inner = self.follow(target, name, depth + 1)
                if inner != target or name in self.mods[target].items:
                    return inner
        return module

    def edges(self) -> dict[tuple[Module, Module], list[tuple[Path, Ref]]]:
        """Sibling edges: (from, to) -> where in the source they come from."""
        out: dict[tuple[Module, Module], list[tuple[Path, Ref]]] = {}
        for module, mf in self.mods.items():
            for ref in mf.refs:
                target = self.resolve(module, ref.path)
                if target is None:
                    continue
                k = 0
                while k < min(len(module), len(target)) and module[k] == target[k]:
                    k += 1
                if k == len(module) or k == len(target):
                    continue  # a module and its own descendant or ancestor: not siblings
                key = (module[: k + 1], target[: k + 1])
                out.setdefault(key, []).append((self._file_of(module, ref), ref))
        return out

    def _file_of(self, module: Module, ref: Ref) -> Path:
        for mf in self.files[module]:
            if ref in mf.refs:
                return mf.file
        return self.mods[module].file


def tarjan(nodes: list[Module], succ: dict[Module, list[Module]]) -> list[list[Module]]:
    """Strongly connected components, iteratively (no recursion limit to worry about)."""
    index: dict[Module, int] = {}
    low: dict[Module, int] = {}
    on_stack: set[Module] = set()
    stack: list[Module] = []
    sccs: list[list[Module]] = []
    counter = 0
    for root in nodes:
        if root in index:
            continue
        work = [(root, iter(succ.get(root, [])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, it = work[-1]
            advanced = False
            for nxt in it:
                if nxt not in index:
                    index[nxt] = low[nxt] = counter
                    counter += 1
                    stack.append(nxt)
                    on_stack.add(nxt)
                    work.append((nxt, iter(succ.get(nxt, []))))
                    advanced = True
                    break
                if nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
            if advanced:
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                scc = []
                while True:
                    top = stack.pop()
                    on_stack.discard(top)
                    scc.append(top)
                    if top == node:
                        break
                sccs.append(sorted(scc))
    return sccs


def name(module: Module) -> str:
    return "/".join(module) or "(crate root)"


def find_cycles(src: Path) -> list[tuple[list[Module], list[str]]]:
    """Each cycle's modules and one line per edge inside it (with where the edge comes from)."""
    crate = Crate(src)
    edges = crate.edges()
    succ: dict[Module, list[Module]] = {}
    for a, b in sorted(edges):
        succ.setdefault(a, []).append(b)
    nodes = sorted(set(succ) | {b for bs in succ.values() for b in bs})
    cycles = []
    for scc in sorted(tarjan(nodes, succ)):
        if len(scc) < 2:
            continue
        members = set(scc)
        lines = []
        for (a, b), whence in sorted(edges.items()):
            if a in members and b in members:
                file, ref = whence[0]
                others = len({(f, r.line) for f, r in whence}) - 1
                more = f" (+{others} more lines)" if others else ""
                rel = file.relative_to(src.parent) if src.parent in file.parents else file
                lines.append(f"  {name(a)} -> {name(b)}: {rel}:{ref.line}: {ref.text}{more}")
        cycles.append((scc, lines))
    return cycles


def print_edges(src: Path) -> int:
    """The whole sibling graph, to see what the script resolved (debugging aid)."""
    for (a, b), whence in sorted(Crate(src).edges().items()):
        file, ref = whence[0]
        print(f"{name(a)} -> {name(b)}  ({file.name}:{ref.line})")
    return 0


def report(src: Path) -> int:
    cycles = find_cycles(src)
    for scc, lines in cycles:
        print(f"import cycle: {' <-> '.join(name(m) for m in scc)}")
        print("\n".join(lines))
    if cycles:
        print(f"{len(cycles)} import cycle(s) between sibling modules under {src}")
        return 1
    print(f"no import cycles between sibling modules under {src}")
    return 0


def self_test() -> int:
    """Small fake crates with and without cycles; the script must tell them apart."""
    cases: list[tuple[str, dict[str, str], list[list[str]]]] = [
        (
            "two files importing each other",
            {
                "lib.rs": "pub mod a;\npub mod b;\npub mod c;\n",
                "a.rs": "use super::b::B;\npub struct A;\n",
                "b.rs": "pub struct B;\nfn f() { let _ = crate::a::A; }\n",
                "c.rs": "use crate::a::A;\n",
            },
            [["a", "b"]],
        ),
        (
            "a three-file cycle through a parent's re-export",
            {
                "lib.rs": "pub mod learn;\n",
                "learn/mod.rs": "pub mod m;\npub mod r;\npub mod t;\npub use t::Options;\n",
                "learn/m.rs": "use super::Options;\npub struct M;\n",
                "learn/t.rs": "use super::r::route;\npub struct Options;\n",
                "learn/r.rs": "use super::{m::M, t};\npub fn route() {}\n",
            },
            [["learn/m", "learn/r", "learn/t"]],
        ),
        (
            "a nested module's use lifts to its top sibling",
            {
                "lib.rs": "pub mod service;\n",
                "service/mod.rs": "pub mod http;\npub mod state;\n",
                "service/http/mod.rs": "pub mod route;\n",
                "service/http/route.rs": "use crate::service::state::AppState;\n",
                "service/state.rs": "pub struct AppState;\nfn f() { super::http::route::g(); }\n",
            },
            [["service/http", "service/state"]],
        ),
        (
            "no cycle: one-way uses, tests, comments and strings left out",
            {
                "lib.rs": "pub mod a;\npub mod b;\n#[cfg(test)]\nmod testutil;\n",
                "a.rs": "use super::b::B;\n// use super::testutil::x; crate::b\n",
                "b.rs": (
                    "pub struct B;\n"
                    'const S: &str = "super::a::A";\n'
                    "const C: char = '\"';\n"
                    "fn f<'a>(x: &'a str) -> &'a str { x }\n"
                    "#[cfg(test)]\n#[allow(dead_code)]\nmod tests {\n"
                    "    use super::super::a::*;\n    fn g() { crate::a::h(); }\n}\n"
                ),
                "testutil.rs": "use crate::a::A;\nuse crate::b::B;\n",
            },
            [],
        ),
        (
            "no cycle: a file and its own directory's children",
            {
                "lib.rs": "pub mod data;\n",
                "data/mod.rs": "pub mod synth;\n",
                "data/synth.rs": "mod json;\npub use json::Writer;\n",
                "data/synth/json.rs": "use super::super::synth::Other;\npub struct Writer;\n",
            },
            [],
        ),
    ]
    failures = 0
    for title, files, expected in cases:
        with tempfile.TemporaryDirectory() as tmp:
            src = Path(tmp) / "src"
            for rel, text in files.items():
                (src / rel).parent.mkdir(parents=True, exist_ok=True)
                (src / rel).write_text(text, encoding="utf-8")
            got = [[name(m) for m in scc] for scc, _ in find_cycles(src)]
        ok = got == expected
        failures += not ok
        print(f"{'ok  ' if ok else 'FAIL'} {title}" + ("" if ok else f": {got} != {expected}"))
    return 1 if failures else 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    default_src = Path(__file__).resolve().parents[2] / "src"
    parser.add_argument("--src", type=Path, default=default_src, help="the crate's src dir")
    parser.add_argument("--self-test", action="store_true", help="check the script itself")
    parser.add_argument("--edges", action="store_true", help="print every sibling edge")
    args = parser.parse_args()
    if args.self_test:
        return self_test()
    if not args.src.is_dir():
        print(f"not a directory: {args.src}", file=sys.stderr)
        return 2
    return print_edges(args.src) if args.edges else report(args.src)


if __name__ == "__main__":
    sys.exit(main())
