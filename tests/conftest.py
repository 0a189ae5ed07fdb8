import os
from pathlib import Path

import pytest

# Tests share one persistent cache folder per run, never the user's home cache.
os.environ.setdefault("JAXPNE_CACHE_DIR", str(Path(__file__).resolve().parent.parent / ".cache" / "test"))
from jaxpne.search.compile_cache import enable_compilation_cache  # noqa: E402 - after the folder is set

enable_compilation_cache()  # the library never turns the cache on by itself; the tests opt in

BENCHMARKS = Path(__file__).resolve().parent.parent.parent / "shared" / "benchmarks"
if not BENCHMARKS.is_dir():  # CI lays shared/ beside the clone; a checkout may carry its own
    BENCHMARKS = Path(__file__).resolve().parent.parent / "shared" / "benchmarks"


def benchmark_problems():
    """(domain, problem) pairs of every problem in shared/benchmarks, sorted."""
    pairs = []
    for domain in sorted(BENCHMARKS.glob("*/domain.pddl")):
        for problem in sorted(domain.parent.glob("*.pddl")):
            if problem.name != "domain.pddl":
                pairs.append((domain, problem))
    return pairs


@pytest.fixture(scope="session")
def benchmarks_dir():
    if not BENCHMARKS.is_dir():
        pytest.fail(f"benchmark folder not found at {BENCHMARKS} (expected ../shared/benchmarks)")
    return BENCHMARKS
