#!/usr/bin/env python3
"""Check that the container image's build stage sees every file the crate reads at compile time.

The binary embeds files with `include_str!`, `include_bytes!` and `sqlx::migrate!`. A Dockerfile
that does not COPY one of them into its build stage, or a `.dockerignore` that excludes it, fails
only inside `podman build`, which CI does not run (it takes 10+ minutes on two cores). This check
takes a fraction of a second: it finds every such path under `src/`, resolves it the way rustc
does (relative to the including file; `migrate!` relative to the crate root), and checks that a
`COPY` of the first stage covers it and that `.dockerignore` lets it through.

  python3 scripts/ci/container_inputs.py              # check the repository
  python3 scripts/ci/container_inputs.py --self-test  # the check itself catches a missing COPY

Standard library only. Exit status 1 names each file the build stage would miss.
"""

from __future__ import annotations

import fnmatch
import re
import sys
import tempfile
from pathlib import Path, PurePosixPath

INCLUDE = re.compile(r'\b(include_str|include_bytes)!\s*\(\s*"([^"]+)"\s*\)')
MIGRATE = re.compile(r'\bmigrate!\s*\(\s*(?:"([^"]+)")?\s*\)')


def compile_time_inputs(root: Path) -> list[str]:
    """Repository-relative paths (POSIX) of every file or folder the crate embeds."""
    found: set[str] = set()
    for source in sorted((root / "src").rglob("*.rs")):
        text = source.read_text(encoding="utf-8")
        for line in text.splitlines():
            if line.lstrip().startswith("//"):
                continue
            for _, rel in INCLUDE.findall(line):
                target = (source.parent / rel).resolve()
                found.add(target.relative_to(root.resolve()).as_posix())
            for rel in MIGRATE.findall(line):
                target = (root / (rel or "migrations")).resolve()
                found.add(target.relative_to(root.resolve()).as_posix())
    return sorted(found)


def build_stage_copies(dockerfile: str) -> list[str]:
    """Sources of the COPY instructions of the first stage (not `--from` copies)."""
    sources: list[str] = []
    stage = 0
    # Join continuation lines, as the Dockerfile parser does.
    logical = re.sub(r"\\\n", " ", dockerfile)
    for line in logical.splitlines():
        words = line.strip().split()
        if not words or words[0].startswith("#"):
            continue
        instruction = words[0].upper()
        if instruction == "FROM":
            stage += 1
            continue
        if stage != 1 or instruction not in ("COPY", "ADD"):
            continue
        args = [w for w in words[1:] if not w.startswith("--")]
        if any(w.startswith("--from") for w in words[1:]) or len(args) < 2:
            continue
        sources.extend(PurePosixPath(s).as_posix().rstrip("/") or "." for s in args[:-1])
    return sources


def copied(path: str, sources: list[str]) -> bool:
    for source in sources:
        if source in (".", "./"):
            return True
        source = source.removeprefix("./")
        if path == source or path.startswith(source + "/") or fnmatch.fnmatch(path, source):
            return True
    return False


def ignored(path: str, patterns: list[str]) -> bool:
    """`.dockerignore` semantics: the last matching pattern wins; a match on a parent excludes."""
    parts = path.split("/")
    prefixes = ["/".join(parts[: i + 1]) for i in range(len(parts))]
    verdict = False
    for raw in patterns:
        negate = raw.startswith("!")
        pattern = raw[1:] if negate else raw
        pattern = pattern.strip().strip("/").removeprefix("./")
        if not pattern:
            continue
        if any(fnmatch.fnmatch(p, pattern) for p in prefixes):
            verdict = not negate
    return verdict


def dockerignore_patterns(root: Path) -> list[str]:
    path = root / ".dockerignore"
    if not path.exists():
        return []
    lines = (l.strip() for l in path.read_text(encoding="utf-8").splitlines())
    return [l for l in lines if l and not l.startswith("#")]


def problems(root: Path) -> list[str]:
    inputs = compile_time_inputs(root)
    if not inputs:
        return ["no include_str!/include_bytes!/migrate! found under src/: is this the crate root?"]
    sources = build_stage_copies((root / "Dockerfile").read_text(encoding="utf-8"))
    patterns = dockerignore_patterns(root)
    found = []
    for path in inputs:
        if not (root / path).exists():
            found.append(f"{path}: included by the crate but missing from the checkout")
        elif not copied(path, sources):
            found.append(f"{path}: not copied by the Dockerfile's build stage")
        elif ignored(path, patterns):
            found.append(f"{path}: copied, but excluded by .dockerignore")
    return found


def self_test() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        (root / "src" / "http").mkdir(parents=True)
        (root / "web").mkdir()
        (root / "web" / "index.html").write_text("<p>")
        (root / "openapi.yaml").write_text("openapi: 3.1.0")
        (root / "src" / "http" / "page.rs").write_text(
            'const A: &str = include_str!("../../web/index.html");\n'
            '// include_str!("../../not/a/real/include")\n'
            'const B: &str = include_str!("../../openapi.yaml");\n'
        )
        dockerfile = root / "Dockerfile"
        dockerfile.write_text(
            "FROM rust AS build\nCOPY src ./src\nCOPY openapi.yaml ./\n"
            "FROM debian\nCOPY --from=build /x /web\n"
        )
        assert problems(root) == ["web/index.html: not copied by the Dockerfile's build stage"], problems(root)
        dockerfile.write_text(
            "FROM rust AS build\nCOPY src ./src\nCOPY openapi.yaml \\\n  web/ ./\nFROM debian\n"
        )
        assert problems(root) == [], problems(root)
        (root / ".dockerignore").write_text("web/\n")
        assert problems(root) == ["web/index.html: copied, but excluded by .dockerignore"], problems(root)
        (root / ".dockerignore").write_text("web/\n!web/index.html\n")
        assert problems(root) == [], problems(root)
    print("container_inputs self-test passed")


def main() -> int:
    if sys.argv[1:] == ["--self-test"]:
        self_test()
        return 0
    root = Path(__file__).resolve().parents[2]
    found = problems(root)
    for line in found:
        print(f"container_inputs: {line}", file=sys.stderr)
    if found:
        return 1
    print(f"container_inputs: {len(compile_time_inputs(root))} compile-time inputs, all in the build stage")
    return 0


if __name__ == "__main__":
    sys.exit(main())
