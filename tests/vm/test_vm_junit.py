"""JUnit XML of a real pytest run read back per node id, as the VM harness does."""

from __future__ import annotations

import subprocess
import sys

import pytest

from roadest_vm import junit
from roadest_vm.errors import VmError
from roadest_vm.junit import Outcome

SAMPLE = """
import pytest

def test_pass():
    print("hello from the test")

def test_fail():
    assert 1 + 1 == 3, "arithmetic"

@pytest.mark.parametrize("x", ["a::b", "c.d"])
def test_param(x):
    pass

class TestGroup:
    def test_in_class(self):
        pytest.skip("not today")

@pytest.mark.xfail(reason="known", strict=True)
def test_known():
    raise ValueError

@pytest.fixture
def broken():
    raise RuntimeError("fixture broke")

def test_setup_error(broken):
    pass
"""
OUTCOMES = {
    "test_pass": Outcome.PASSED,
    "test_fail": Outcome.FAILED,
    "test_param[a::b]": Outcome.PASSED,
    "test_param[c.d]": Outcome.PASSED,
    "TestGroup::test_in_class": Outcome.SKIPPED,
    "test_known": Outcome.XFAILED,
    "test_setup_error": Outcome.FAILED,
}


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    root = tmp_path_factory.mktemp("junit")
    (root / "pkg").mkdir()
    (root / "pkg" / "test_sample.py").write_text(SAMPLE)
    xml = root / "junit.xml"
    subprocess.run(
        [sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-q", f"--junitxml={xml}",
         "-o", "junit_logging=all", "--rootdir", str(root), "pkg"],
        cwd=root, capture_output=True, text=True, check=False,
    )  # fmt: skip
    return junit.parse(xml.read_text())


def test_every_node_id_finds_its_outcome(report):
    for suffix, outcome in OUTCOMES.items():
        result = report[junit.junit_key(f"pkg/test_sample.py::{suffix}")]
        assert result.outcome is outcome, suffix
    assert len(report) == len(OUTCOMES)


def test_failure_and_skip_texts_come_along(report):
    failed = report[junit.junit_key("pkg/test_sample.py::test_fail")]
    assert "arithmetic" in failed.message and "assert 1 + 1 == 3" in failed.details
    errored = report[junit.junit_key("pkg/test_sample.py::test_setup_error")]
    assert "fixture broke" in errored.details
    skipped = report[junit.junit_key("pkg/test_sample.py::TestGroup::test_in_class")]
    assert skipped.message == "not today"
    passed = report[junit.junit_key("pkg/test_sample.py::test_pass")]
    assert "hello from the test" in passed.details


def test_junit_key_mirrors_pytest():
    assert junit.junit_key("tests/vcan/test_bus.py::TestX::test_y[a::b]") == (
        "tests.vcan.test_bus.TestX",
        "test_y[a::b]",
    )
    assert junit.junit_key("t.py::test_z") == ("t", "test_z")


def test_unreadable_xml_is_a_vm_error():
    with pytest.raises(VmError, match="unreadable JUnit XML"):
        junit.parse("<testsuites><testcase")
