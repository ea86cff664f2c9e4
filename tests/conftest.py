"""Fixtures shared by the tests, and the test-run rules.

The tests import pneumo as installed (``pip install ".[test]"``, or ``pip install -e
".[test]"`` while developing, see the README): its kernel compiled ahead of time at the
install, as a user gets it.  A command run in a subprocess gets the same pneumo through
:func:`pneumo_env`, and :func:`pneumo_cli` runs ``python -m pneumo`` with it, as a
user's shell would.  Plain helpers (scenario texts, balances) stay in ``helpers.py``,
which the tests import (this file imports nothing from it, so that a broken helper
fails only the tests that use it).

Test-run rules: under CI, a skip for a tool that .ci/run installs is a failure; every run
ends with the list of its skips and their reasons.

CI (``CI=true``, which .ci/run sets) must not go green when ``apt-get`` failed and
every browser, MP4, software-in-the-loop and simulated-Arduino test skipped.  A
skip whose reason names one of the Debian packages of ``.ci/run`` (read from its
``DEBIAN_PACKAGES`` line), or says pneumo is not installed (``.ci/run`` installs
it), is reported as a failure there.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import pytest

# A shell starts a background command of a script with SIGINT ignored, and an ignored
# signal stays ignored in every process started from it: the commands the tests stop
# with Ctrl-C (serve, sweep, serve-plant) would then never see it.  The tests need
# Ctrl-C to work in their subprocesses, so the test run takes it back (a handler, unlike
# an ignored signal, returns to its default in the programs it starts).
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

try:
    import pneumo
except ImportError:  # pragma: no cover - a checkout not installed yet
    raise pytest.UsageError(
        "pneumo is not installed in this environment: the tests run the installed package "
        "(README: pip install -e \".[test]\" in the checkout, or pip install \".[test]\")"
    ) from None

#: the folder of the pneumo the tests import (the installed package, also
#: ``helpers.PACKAGE``)
PACKAGE = Path(pneumo.__file__).resolve().parent
PneumoCli = Callable[[list[str], Path], "subprocess.CompletedProcess[str]"]


@pytest.fixture(scope="session")
def pneumo_env() -> dict[str, str]:
    """The environment of a subprocess that runs the pneumo the tests import.

    The installed package (this environment's, found by ``sys.executable``) and
    matplotlib without a display.  A copy: a test may change it.
    """
    env = dict(os.environ)
    env["MPLBACKEND"] = "Agg"
    return env


@pytest.fixture(scope="session")
def src_env(pneumo_env: dict[str, str]) -> dict[str, str]:
    """:func:`pneumo_env` under its name from when the tests ran the source tree."""
    return dict(pneumo_env)


@pytest.fixture
def pneumo_cli(pneumo_env: dict[str, str]) -> PneumoCli:
    """``pneumo_cli(ARGS, cwd)``: ``python -m pneumo ARGS`` in ``cwd``, its output captured."""

    def run(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, "-m", "pneumo", *args], cwd=cwd,
                              env=dict(pneumo_env), capture_output=True, text=True,
                              timeout=300)

    return run


class CliRun(NamedTuple):
    """What a ``pneumo`` command gave: its exit code and its output (as a subprocess's)."""

    returncode: int
    stdout: str
    stderr: str


RunCli = Callable[..., CliRun]


@pytest.fixture
def run_cli(capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> RunCli:
    """``run_cli(ARGS, cwd=None)``: ``pneumo ARGS`` in this process (``cli.main``), in
    ``cwd``; its exit code and output as :func:`pneumo_cli` gives them.

    A third of a second where a subprocess takes three: the refusals and the command
    line's behaviour are tested this way, and a handful of them end to end with
    :func:`pneumo_cli`.  An exception out of the command fails the test with its
    traceback (a subprocess would have printed it).
    """
    from pneumo import cli

    def run(args: list[str], cwd: Path | None = None) -> CliRun:
        if cwd is not None:
            monkeypatch.chdir(cwd)
        # 'pneumo run' takes SIGTERM for itself: the test run gets its own back
        previous = signal.getsignal(signal.SIGTERM)
        capsys.readouterr()
        try:
            code: object = cli.main(list(args))
        except SystemExit as exc:  # argparse: --help (0) and bad usage (2)
            code = exc.code
        finally:
            signal.signal(signal.SIGTERM, previous)
        out = capsys.readouterr()
        returncode = 0 if code is None else code if isinstance(code, int) else 1
        return CliRun(returncode, out.out, out.err)

    return run


@pytest.fixture(scope="session")
def python_loop() -> Callable[[Path], Any]:
    """``python_loop(PATH)``: the control example's run on the Python reference loop, made
    once a session and shared (the compiled loop and the C step are checked against it).

    A session's fixture is a worker's under pytest-xdist: the modules that share it run
    on one worker (:func:`pytest_xdist_make_scheduler`).  The result is shared: read it,
    do not change it.
    """
    runs: dict[Path, Any] = {}

    def run(path: Path) -> Any:
        key = Path(path).resolve()
        if key not in runs:
            runs[key] = pneumo.load(key).run(loop="python")
        return runs[key]

    return run


#: modules whose tests share a session fixture's runs (:func:`python_loop`): one worker
#: runs them all, so that each run is made once
SHARING = {"tests/test_compiled_loop.py": "python_loop", "tests/test_export.py": "python_loop"}


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_make_scheduler(config: pytest.Config, log: Any) -> Any:
    """pytest-xdist's ``--dist loadscope`` (a module's tests on one worker, for its
    module fixtures), with the modules of :data:`SHARING` as one scope."""
    from xdist.scheduler import LoadScopeScheduling

    class ModulesTogether(LoadScopeScheduling):  # type: ignore[misc]
        def _split_scope(self, nodeid: str) -> str:
            module = nodeid.split("::", 1)[0]
            return SHARING.get(module, module)

    if config.getoption("dist") != "loadscope":
        return None
    return ModulesTogether(config, log)


CI_RUN = Path(__file__).resolve().parents[1] / ".ci" / "run"
#: skip reasons naming something .ci/run provides besides its Debian packages
INSTALLED_BY_CI = ("pneumo is not installed",)


def ci_packages(path: Path = CI_RUN) -> list[str]:
    """The Debian packages ``.ci/run`` installs (its ``DEBIAN_PACKAGES=(...)`` line)."""
    try:
        text = path.read_text()
    except OSError:
        return []
    match = re.search(r"^DEBIAN_PACKAGES=\(([^)]*)\)", text, re.MULTILINE)
    return match.group(1).split() if match else []


def under_ci() -> bool:
    """Whether this run is CI's (``CI`` set to true, as CI services and .ci/run do)."""
    return os.environ.get("CI", "").strip().lower() in ("1", "true", "yes")


def ci_tool(reason: str, packages: list[str]) -> str | None:
    """The package (or thing) .ci/run installs that ``reason`` says is missing, if any.

    >>> ci_tool("MP4 needs ffmpeg: install the Debian package 'ffmpeg'", ["ffmpeg"])
    'ffmpeg'
    >>> ci_tool("needs /proc to find the worker processes", ["ffmpeg"]) is None
    True
    """
    for package in sorted(packages, key=len, reverse=True):
        if re.search(rf"(?<![\w-]){re.escape(package)}(?![\w-])", reason):
            return package
    for phrase in INSTALLED_BY_CI:
        if phrase in reason:
            return phrase
    return None


def _reason(report: Any) -> str:
    longrepr = report.longrepr
    if isinstance(longrepr, tuple) and len(longrepr) == 3:
        return str(longrepr[2]).removeprefix("Skipped: ")
    return str(longrepr)


_SKIPS: list[tuple[str, str]] = []


_CI_FAILURES: list[tuple[str, str]] = []


def _ci_failure(report: Any) -> str | None:
    """The failure a skipped ``report`` is under CI (a tool .ci/run installs), or None."""
    if not report.skipped or hasattr(report, "wasxfail") or not under_ci():
        return None
    reason = _reason(report)
    tool = ci_tool(reason, ci_packages())
    if tool is None:
        return None
    return (f"CI=true: skipped for want of {tool}, which .ci/run installs; the install "
            f"failed or was skipped ({reason})")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]) -> Any:
    # where the test runs (a worker of pytest-xdist, or this process): the report leaves
    # as a failure
    outcome = yield
    report = outcome.get_result()
    message = _ci_failure(report)
    if message is not None:
        report.outcome = "failed"
        report.longrepr = message


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    # where the run is reported (pytest-xdist's controller, or this process): the list
    if report.skipped and not hasattr(report, "wasxfail"):
        _SKIPS.append((report.nodeid, _reason(report)))


def pytest_collectreport(report: pytest.CollectReport) -> None:
    # a whole module skipped at import (pytest.skip(allow_module_level=True), importorskip);
    # a failed collection would stop the whole run: the module counts as failed at the end
    if not report.skipped:
        return
    message = _ci_failure(report)
    if message is None:
        _SKIPS.append((report.nodeid, _reason(report)))
    else:
        _CI_FAILURES.append((report.nodeid, message))


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    if _CI_FAILURES and exitstatus == pytest.ExitCode.OK:
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_terminal_summary(terminalreporter: Any) -> None:
    """End every run with its skips and their reasons (none: says so)."""
    write = terminalreporter.write_line
    if _CI_FAILURES:
        terminalreporter.section("skipped modules that fail under CI", sep="-")
        for nodeid, message in _CI_FAILURES:
            write(f"FAILED {nodeid}: {message}")
    terminalreporter.section("skips", sep="-")
    if not _SKIPS:
        write("no test skipped")
        return
    write(f"{len(_SKIPS)} skipped:")
    for nodeid, reason in _SKIPS:
        write(f"  {nodeid}: {reason}")
