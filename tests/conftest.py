"""Shared fixtures: both linking kernels, and shapes the topology tests reuse."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, settings

from ropeplan.topology.linking import _numba_kernel, use_kernel

settings.register_profile(
    "ropeplan", max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
settings.load_profile("ropeplan")

KERNELS = ["numpy"] + (["numba"] if _numba_kernel() is not None else [])


@pytest.fixture(params=KERNELS)
def kernel(request: pytest.FixtureRequest):
    """Run the test once with each available linking kernel."""
    with use_kernel(request.param):
        yield request.param


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("ropeplan")
    group.addoption(
        "--slow-sample",
        type=int,
        default=None,
        metavar="N",
        help="run only N of the tests marked slow (all by default), chosen by --slow-seed, and in any case one of each "
        "group of slow tests (a whole trial of each task, a benchmark run: @pytest.mark.slow(group=...))",
    )
    group.addoption(
        "--slow-seed",
        default=None,
        help="which slow tests --slow-sample picks (default: the commit under test, so a commit passes or fails the "
        "same way on any day, and the sample changes from commit to commit)",
    )


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    n = config.getoption("--slow-sample")
    if n is None:
        return
    import hashlib

    seed = _slow_seed(config)
    slow = [item for item in items if item.get_closest_marker("slow") is not None]

    def rank(item: pytest.Item) -> str:
        return hashlib.sha256(f"{seed}:{item.nodeid}".encode()).hexdigest()

    keep = _sample(sorted(slow, key=rank), max(n, 0))
    skipped = [item for item in slow if item.nodeid not in keep]
    for item in skipped:
        item.add_marker(pytest.mark.skip(reason=f"not in this commit's sample of slow tests (--slow-seed {seed})"))


def _sample(ranked: list[pytest.Item], n: int) -> set[str]:
    """The node ids of the first test of each slow group in ``ranked`` (the order of the seed), then of the first
    others, ``n`` in all at least."""
    keep: dict[str, str] = {}  # group -> the node id that stands for it
    for item in ranked:
        group = item.get_closest_marker("slow").kwargs.get("group")  # type: ignore[union-attr]
        if group is not None and group not in keep:
            keep[group] = item.nodeid
    chosen = set(keep.values())
    for item in ranked:
        if len(chosen) >= max(n, len(keep)):
            break
        chosen.add(item.nodeid)
    return chosen


def pytest_report_header(config: pytest.Config) -> str | None:
    n = config.getoption("--slow-sample")
    if n is None:
        return None
    return f"ropeplan: a sample of {n} slow tests, --slow-seed {_slow_seed(config)}"


def _slow_seed(config: pytest.Config) -> str:
    given = config.getoption("--slow-seed")
    if given:
        return str(given)
    import subprocess

    try:
        head = subprocess.run(
            ["git", "rev-parse", "--short=12", "HEAD"],
            cwd=config.rootpath,
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        head = ""
    return head or "no-commit"  # not a git checkout (an unpacked sdist): one fixed sample
