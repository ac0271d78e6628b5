#!/usr/bin/env python3
"""Reads a hilbench JUnit XML file with junitparser (an outside JUnit reader) and prints, per
suite, `SUITE <name> tests=<n> failures=<f>` and, per failed case, `FAIL <suite> :: <case> ::
<message>`. Exits non-zero if the file does not parse or the counts in the attributes disagree
with the test cases it holds."""
import sys

from junitparser import Failure, JUnitXml

xml = JUnitXml.fromfile(sys.argv[1])
suites = list(xml) if hasattr(xml, "__iter__") else [xml]
for suite in suites:
    cases = list(suite)
    failed = [c for c in cases if any(isinstance(r, Failure) for r in c.result)]
    if suite.tests != len(cases) or suite.failures != len(failed):
        sys.exit(f"{suite.name}: attributes say {suite.tests} tests / {suite.failures} failures, "
                 f"the file holds {len(cases)} / {len(failed)}")
    print(f"SUITE {suite.name} tests={len(cases)} failures={len(failed)}")
    for c in failed:
        msg = next(r.message for r in c.result if isinstance(r, Failure))
        print(f"FAIL {suite.name} :: {c.name} :: {msg}")
