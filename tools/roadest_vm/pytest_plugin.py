"""pytest hooks that run the ``vcan``-marked tests natively or inside the VM.

Loaded by the root ``tests/conftest.py``. After collection (and after ``-m``/``-k`` deselection)
the selected ``vcan`` items are routed:

* a native ``vcan0`` is usable (or ``ROADEST_VCAN=native``): they run here, unchanged;
* otherwise (or ``ROADEST_VCAN=vm``): each is replaced by a proxy with the same node id. The first
  proxy to run boots the VM once for all of them, running ``python -m pytest <node ids>`` inside
  with ``ROADEST_IN_VM=1`` (so the inner run takes the native route on the guest's vcan0), and each
  proxy then reports its own test's outcome from the inner JUnit XML, failure text included;
* if the VM cannot be built or booted, every proxy fails with the reason. Nothing is skipped for
  lack of vcan; a test that skips itself inside the VM fails instead when ``CI=true``, unless
  its reason starts with :data:`NOT_REAL_TIME` (the host gave the guest too little CPU for a
  real-time measurement, after the test checked what holds under any load).

The ``systemd``-marked tests (``tests/systemd``, ``make test-systemd``) always run in the systemd
guest (:mod:`roadest_vm.rootfs`): the same proxies, one boot for all of them, the inner
pytest run by the guest's own Python as root once systemd has reached ``multi-user.target``.
Inside that guest (``ROADEST_GUEST=systemd``) they run as they are.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from roadest_vm import junit, rootfs
from roadest_vm.errors import VmError
from roadest_vm.runner import (
    GUEST_KIND_ENV,
    IN_VM_ENV,
    VmRun,
    build_image,
    choose_accel,
    new_share,
    run_in_vm,
    tail,
)
from roadest_vm.vcan import native_vcan_problem

MARK = "vcan"
SYSTEMD_MARK = "systemd"
#: the start of the one skip reason CI accepts from inside the VM: a real-time figure (the ISE
#: of a live loop) that the run could not measure because the emulated guest was starved of CPU
#: (the test says by how much, and checked its load-independent rules first)
NOT_REAL_TIME = "not real time:"


def skip_allowed(reason: str, environ: Mapping[str, str]) -> bool:
    """May a vcan test skip itself inside the VM? Not under ``CI=true`` (a skip there would hide
    a missing bus), but for a real-time figure the starved guest could not measure."""
    return environ.get("CI", "").lower() != "true" or reason.startswith(NOT_REAL_TIME)


#: the systemd tests' directory: the inner run loads no conftest above it (the guest has only
#: the product's runtime, not the test dependencies of the checkout)
SYSTEMD_TESTS = Path("tests") / "systemd"
GUEST_PYTHON = "/usr/bin/python3"
MODE_ENV = "ROADEST_VCAN"  #: auto (default), native or vm
TIMEOUT_ENV = "ROADEST_VM_TIMEOUT_S"
_SESSION = pytest.StashKey["VmSession"]()
_SYSTEMD_SESSION = pytest.StashKey["VmSession"]()


class HarnessFailure(Exception):
    """A vcan test failed inside the VM, or could not be run at all (the text says which)."""


@dataclass(frozen=True)
class Route:
    where: str  #: "native" or "vm"
    why: str  #: why not native (empty for native)


def choose_route(environ: dict[str, str] | None = None) -> Route:
    env = os.environ if environ is None else environ
    mode = env.get(MODE_ENV, "auto").strip().lower() or "auto"
    if mode not in ("auto", "native", "vm"):
        raise pytest.UsageError(f"{MODE_ENV}={mode!r}: expected auto, native or vm")
    if mode == "vm" and env.get(IN_VM_ENV) != "1":
        return Route("vm", f"{MODE_ENV}=vm")
    problem = native_vcan_problem()
    if problem is None:
        return Route("native", "")
    if env.get(IN_VM_ENV) == "1":
        return Route("native", f"inside the VM, but {problem}")
    if mode == "native":
        return Route("native", f"{MODE_ENV}=native, but {problem}")
    return Route("vm", f"no native vcan: {problem}")


def inner_pytest_argv(
    config: pytest.Config,
    nodeids: list[str],
    junit_xml: Path,
    python: str = sys.executable,
    confcutdir: Path | None = None,
) -> list[str]:
    """The pytest command run in the guest for ``nodeids``."""
    argv = [python, "-m", "pytest", "-p", "no:cacheprovider", "-q", "-rfEs", "--color=no"]
    argv += ["--rootdir", str(config.rootpath)]
    if config.inipath is not None:
        argv += ["-c", str(config.inipath)]
    if confcutdir is not None:
        argv += ["--confcutdir", str(confcutdir)]
    argv += [f"--junitxml={junit_xml}", "-o", "junit_family=xunit2", "-o", "junit_logging=all"]
    return [*argv, "--", *nodeids]


class VmSession:
    """One VM boot running every selected vcan test; results looked up per node id."""

    def __init__(
        self,
        config: pytest.Config,
        nodeids: list[str],
        why_not_native: str,
        guest: str = MARK,
    ) -> None:
        self.config = config
        self.guest = guest  #: ``vcan`` (the host's root) or ``systemd`` (the systemd guest)
        self.nodeids = nodeids
        self.why_not_native = why_not_native
        self.run: VmRun | None = None
        self.results: dict[tuple[str, str], junit.CaseResult] = {}
        self.error: str | None = None
        self.inner_tail = ""
        self._started = False

    def fail_all(self, reason: str) -> None:
        """Make every test of the session fail with ``reason`` without booting."""
        self._started = True
        self.error = reason

    def result_for(self, nodeid: str) -> junit.CaseResult:
        if not self._started:
            self._started = True
            self._boot()
        if self.error is not None:
            raise HarnessFailure(self.error)
        result = self.results.get(junit.junit_key(nodeid))
        if result is None:
            assert self.run is not None
            raise HarnessFailure(
                f"no result for {nodeid} from the VM run (inner pytest exit {self.run.returncode},"
                f" log {self.run.serial_log}):\n{self.inner_tail}"
            )
        return result

    def _boot(self) -> None:
        what = self.guest
        self._say(f"{what}: {self.why_not_native}; running {len(self.nodeids)} test(s) in the VM")
        start = time.monotonic()
        try:
            image = build_image()
            accel = choose_accel(image)
            share = new_share(image.cache)
            report = share / "junit.xml"
            if self.guest == SYSTEMD_MARK:
                systemd = rootfs.prepare(image.cache, self.config.rootpath)
                confcutdir = self.config.rootpath / SYSTEMD_TESTS
                argv = inner_pytest_argv(
                    self.config, self.nodeids, report, GUEST_PYTHON, confcutdir
                )
            else:
                systemd = None
                argv = inner_pytest_argv(self.config, self.nodeids, report)
            verbose = self.config.get_verbosity() >= 2
            self.run = run_in_vm(
                argv,
                cwd=self.config.rootpath,
                timeout_s=float(os.environ.get(TIMEOUT_ENV, "900")),
                image=image,
                accel=accel,
                share=share,
                echo=self._say if verbose else None,
                systemd=systemd,
            )
        except VmError as exc:
            self.error = f"{what} tests cannot run: {self.why_not_native}, and the VM failed: {exc}"
            return
        self.inner_tail = tail(self.run.output())
        if not report.is_file():
            self.error = (
                f"the VM run wrote no {report.name} (inner pytest exit {self.run.returncode},"
                f" log {self.run.serial_log}):\n{self.inner_tail}"
            )
            return
        try:
            self.results = junit.parse(report.read_text())
        except VmError as exc:
            self.error = f"{report}: {exc}"
            return
        self._say(
            f"{what}: VM ({self.run.accel.value}) done in {time.monotonic() - start:.1f} s,"
            f" ready after {self.run.boot_to_ready_s or float('nan'):.1f} s,"
            f" inner pytest exit {self.run.returncode}; log {self.run.serial_log}"
        )

    def _say(self, line: str) -> None:
        reporter = self.config.pluginmanager.get_plugin("terminalreporter")
        capture = self.config.pluginmanager.get_plugin("capturemanager")
        if reporter is None or capture is None:
            return
        with capture.global_and_fixture_disabled():
            reporter.write_line(line)


class VcanVmItem(pytest.Item):
    """Stands in for a vcan test that runs inside the VM; same node id, outcome from the VM."""

    def __init__(self, *, session_vm: VmSession, original: pytest.Item, **kwargs: object) -> None:
        super().__init__(**kwargs)  # type: ignore[arg-type]
        self.session_vm = session_vm
        self.original_nodeid = original.nodeid
        self.own_markers.extend(original.iter_markers())
        self.keywords.update(original.keywords)

    def runtest(self) -> None:
        result = self.session_vm.result_for(self.original_nodeid)
        if result.outcome is junit.Outcome.PASSED:
            return
        if result.outcome is junit.Outcome.XFAILED:
            pytest.xfail(f"(in the VM) {result.message}")
        if result.outcome is junit.Outcome.SKIPPED:
            if not skip_allowed(result.message, os.environ):
                raise HarnessFailure(
                    f"skipped inside the VM, and CI=true forbids skipping vcan tests: "
                    f"{result.message}\n{result.details}"
                )
            pytest.skip(f"(in the VM) {result.message}")
        raise HarnessFailure(f"failed inside the VM: {result.message}\n{result.details}")

    @property
    def location_text(self) -> str:
        return f"{self.session_vm.guest}, in the VM"

    def repr_failure(  # signature as in pytest.Item
        self, excinfo: pytest.ExceptionInfo[BaseException], style: Any = None
    ) -> Any:
        if isinstance(excinfo.value, HarnessFailure):
            return str(excinfo.value)
        return super().repr_failure(excinfo, style=style)

    @classmethod
    def standing_in_for(cls, original: pytest.Item, session_vm: VmSession) -> VcanVmItem:
        if original.parent is None:
            raise pytest.UsageError(f"{original.nodeid}: a vcan test item without a parent")
        item: VcanVmItem = cls.from_parent(
            original.parent, name=original.name, session_vm=session_vm, original=original
        )
        return item

    def reportinfo(self) -> tuple[Path, int | None, str]:
        return self.path, None, f"{self.name} [{self.location_text}]"


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(
    session: pytest.Session, config: pytest.Config, items: list[pytest.Item]
) -> None:
    systemd_items = [item for item in items if item.get_closest_marker(SYSTEMD_MARK) is not None]
    if systemd_items and os.environ.get(GUEST_KIND_ENV) != SYSTEMD_MARK:
        vm_systemd = VmSession(
            config,
            [item.nodeid for item in systemd_items],
            "systemd as PID 1 is in the systemd guest only",
            guest=SYSTEMD_MARK,
        )
        config.stash[_SYSTEMD_SESSION] = vm_systemd
        systemd_proxies = {
            item.nodeid: VcanVmItem.standing_in_for(item, vm_systemd) for item in systemd_items
        }
        items[:] = [systemd_proxies.get(item.nodeid, item) for item in items]
    vcan_items = [
        item
        for item in items
        if item.get_closest_marker(MARK) is not None
        and item.get_closest_marker(SYSTEMD_MARK) is None
    ]
    if not vcan_items:
        return
    route = choose_route()
    if route.where == "native" and not route.why:
        return
    vm = VmSession(config, [item.nodeid for item in vcan_items], route.why)
    if route.where == "native":  # forced native, or inside the VM, with no usable vcan0
        vm.fail_all(f"vcan test cannot run: {route.why}")
    config.stash[_SESSION] = vm
    proxies = {item.nodeid: VcanVmItem.standing_in_for(item, vm) for item in vcan_items}
    items[:] = [proxies.get(item.nodeid, item) for item in items]


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> None:
    _summary_vcan(terminalreporter)
    vm = terminalreporter.config.stash.get(_SYSTEMD_SESSION, None)
    if vm is None or vm.run is None:
        return
    run = vm.run
    terminalreporter.write_sep("-", "systemd tests in the VM")
    terminalreporter.write_line(
        f"{len(vm.nodeids)} test(s), accel {run.accel.value}, multi-user.target reached "
        f"{run.multi_user_s or float('nan'):.1f} s after boot (guest monotonic clock), tests "
        f"started {run.boot_to_ready_s or float('nan'):.1f} s after qemu start, whole VM run "
        f"{run.wall_s:.1f} s, inner pytest exit {run.returncode}; console log {run.serial_log}"
    )


def _summary_vcan(terminalreporter: pytest.TerminalReporter) -> None:
    vm = terminalreporter.config.stash.get(_SESSION, None)
    if vm is None or vm.run is None:
        return
    run = vm.run
    terminalreporter.write_sep("-", "vcan tests in the VM")
    terminalreporter.write_line(
        f"{len(vm.nodeids)} test(s), accel {run.accel.value}, vcan up after "
        f"{run.boot_to_ready_s or float('nan'):.1f} s (guest uptime "
        f"{run.guest_ready_uptime_s or float('nan'):.1f} s), whole VM run {run.wall_s:.1f} s, "
        f"inner pytest exit {run.returncode}; console log {run.serial_log}"
    )
