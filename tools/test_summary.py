#!/usr/bin/env python3
# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Sum the JUnit results colcon left in build/ and fail on failures or on zero tests.

Prints one plain line ``N passed, N failed, N skipped`` plus a line per package, and exits
non-zero when any test failed or errored, when no test ran at all, or when a Python
package of the workspace ran none (an empty test suite must not pass as green).
"""
import pathlib
import sys
import xml.etree.ElementTree as ET


def _python_packages(workspace: pathlib.Path):
    """Names of the workspace's ament_python packages (each must run at least one test)."""
    for manifest in [*workspace.glob("src/*/package.xml"), workspace / "test" / "package.xml"]:
        if manifest.exists():
            root = ET.parse(manifest).getroot()
            if root.findtext("export/build_type") == "ament_python":
                yield root.findtext("name")


def main(build_dir: str) -> int:
    build = pathlib.Path(build_dir)
    totals = {"tests": 0, "failures": 0, "errors": 0, "skipped": 0}
    per_package = {}
    for xml in sorted(build.glob("*/pytest.xml")):
        root = ET.parse(xml).getroot()
        suites = [root] if root.tag == "testsuite" else list(root.iter("testsuite"))
        counts = {k: sum(int(s.get(k, 0)) for s in suites) for k in totals}
        per_package[xml.parent.name] = counts
        for k in totals:
            totals[k] += counts[k]
    python_packages = sorted(_python_packages(build.parent))
    failed = totals["failures"] + totals["errors"]
    passed = totals["tests"] - failed - totals["skipped"]
    for name, c in per_package.items():
        print(f"  {name}: {c['tests']} tests, {c['failures'] + c['errors']} failed, {c['skipped']} skipped")
    silent = [p for p in python_packages if per_package.get(p, {}).get("tests", 0) == 0]
    print(f"{passed} passed, {failed} failed, {totals['skipped']} skipped")
    if totals["tests"] == 0:
        print("test_summary: no test ran", file=sys.stderr)
        return 1
    if silent:
        print(f"test_summary: packages that ran no test: {', '.join(silent)}", file=sys.stderr)
        return 1
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "build"))
