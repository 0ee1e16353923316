"""Checks that the generated clients hold every schema of openapi.yaml, which the generators
do not always say when they drop one (openapi-python-client turns a union it cannot model
into `Any` without a warning; openapi-typescript turns an object without properties into
`Record<string, never>`). Called by scripts/ci/clients.sh.

  python3 scripts/ci/clients_complete.py --spec openapi.yaml \
      --python target/clients/python/routelore_client --typescript target/clients/ts/api.d.ts

The Python client must have a model class named after every component that is an object or
an enum (a union or an array component has no class of its own: its uses are typed with its
alternatives), and no model field typed `Any`. The TypeScript types must declare every
component, none of them empty.
"""

import argparse
import re
import sys
from pathlib import Path

import yaml


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--spec", default="openapi.yaml")
    parser.add_argument("--python", required=True, help="the generated package's folder")
    parser.add_argument("--typescript", required=True, help="the generated .d.ts file")
    args = parser.parse_args()
    schemas = yaml.safe_load(Path(args.spec).read_text())["components"]["schemas"]
    problems = python_problems(schemas, Path(args.python)) + typescript_problems(
        schemas, Path(args.typescript).read_text()
    )
    for problem in problems:
        print(f"incomplete client: {problem}", file=sys.stderr)
    if problems:
        sys.exit(1)
    classes = sum(1 for s in schemas.values() if has_class(s))
    print(
        f"complete: {len(schemas)} schemas, {classes} Python model classes, "
        f"{len(schemas)} TypeScript types"
    )


def has_class(schema):
    return schema.get("type") == "object" or "enum" in schema


def python_problems(schemas, package):
    exported = (package / "models" / "__init__.py").read_text()
    problems = [
        f"Python: no model class {name}"
        for name, schema in schemas.items()
        if has_class(schema) and f'"{name}"' not in exported
    ]
    # A field typed `Any` (the whole annotation, or a union member) is a schema dropped.
    field = re.compile(r"^    (\w+): (.+?)(?: = .*)?$")
    for path in sorted((package / "models").glob("*.py")):
        for line in path.read_text().splitlines():
            m = field.match(line)
            if m and m.group(1) != "additional_properties" and re.search(r"\bAny\b", m.group(2)):
                problems.append(f"Python: {path.name}: `{m.group(1)}: {m.group(2)}`")
    return problems


def typescript_problems(schemas, declarations):
    block = declarations.split("    schemas: {", 1)[-1]
    problems = []
    for name in schemas:
        m = re.search(rf"^        {re.escape(name)}: (.*)$", block, re.MULTILINE)
        if m is None:
            problems.append(f"TypeScript: no type {name}")
        elif m.group(1).rstrip(";") in ("unknown", "Record<string, never>", "never"):
            problems.append(f"TypeScript: {name} is `{m.group(1)}`")
    return problems


if __name__ == "__main__":
    main()
