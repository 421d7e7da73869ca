"""Per-test outcomes from a pytest JUnit XML report (the inner pytest run in the VM).

A test is found by the (classname, name) pair that pytest's junitxml plugin derives from its node
id; :func:`junit_key` computes the same pair from the node id, so no reverse mapping is guessed.
"""

from __future__ import annotations

import enum
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass

from roadest_vm.errors import VmError


class Outcome(enum.Enum):
    PASSED = "passed"
    FAILED = "failed"
    SKIPPED = "skipped"
    XFAILED = "xfailed"


@dataclass(frozen=True)
class CaseResult:
    """One ``<testcase>``: its outcome, and the failure or skip text when there is one."""

    classname: str
    name: str
    outcome: Outcome
    message: str = ""
    details: str = ""  #: traceback(s) and captured output
    duration_s: float = 0.0


def junit_key(nodeid: str) -> tuple[str, str]:
    """(classname, name) of a node id, as pytest's junitxml ``mangle_test_address`` makes them.

    ``tests/vcan/test_bus.py::TestX::test_y[a::b]``
    -> ``("tests.vcan.test_bus.TestX", "test_y[a::b]")``
    """
    path, bracket, params = nodeid.partition("[")
    names = path.split("::")
    names[0] = re.sub(r"\.py$", "", names[0].replace("/", "."))
    names[-1] += bracket + params
    return ".".join(names[:-1]), names[-1]


def parse(xml_text: str) -> dict[tuple[str, str], CaseResult]:
    """Every ``<testcase>`` of the report, keyed on (classname, name)."""
    try:
        root = ET.fromstring(xml_text)
    except ET.ParseError as exc:
        raise VmError(f"unreadable JUnit XML: {exc}") from exc
    results: dict[tuple[str, str], CaseResult] = {}
    for case in root.iter("testcase"):
        result = _case(case)
        results[(result.classname, result.name)] = result
    return results


def _case(case: ET.Element) -> CaseResult:
    classname, name = case.get("classname", ""), case.get("name", "")
    duration_s = float(case.get("time", "0") or 0)
    problems = [c for c in case if c.tag in ("failure", "error")]
    skipped = case.find("skipped")
    captured = [
        f"--- captured {c.tag} ---\n{c.text}"
        for c in case
        if c.tag in ("system-out", "system-err") and (c.text or "").strip()
    ]
    if problems:
        outcome = Outcome.FAILED
        message = "; ".join(f"{p.tag}: {p.get('message', '')}".strip() for p in problems)
        details = "\n".join([*((p.text or "") for p in problems), *captured])
    elif skipped is not None:
        outcome = Outcome.XFAILED if skipped.get("type") == "pytest.xfail" else Outcome.SKIPPED
        message = skipped.get("message", "")
        details = skipped.text or ""
    else:
        outcome, message, details = Outcome.PASSED, "", "\n".join(captured)
    return CaseResult(classname, name, outcome, message, details, duration_s)
