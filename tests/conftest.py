import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

# Tests share one persistent cache folder per run, never the user's home cache.
os.environ.setdefault("JAXPNE_CACHE_DIR", str(ROOT / ".cache" / "test"))
# Compiled searches are kept only where a user opts in (they are compiled code); the tests opt in
# for their own folder above, so that the suite compiles each search loop once per run, not once per
# process (tests/test_compile_cache.py checks that nothing is kept without the opt-in).
os.environ.setdefault("JAXPNE_COMPILE_CACHE", "1")
# How XLA:CPU compiles the search loops is the engine's own choice (jaxpne.search.jax), made as the
# command line's processes make it: the tests set no flags. The op-by-op loops keep their own tests
# (an explicit ``walk_from``).

# The 30 IPC problems (`-m ipc` only): ../shared/benchmarks beside the checkout, or $JAXPNE_IPC_BENCHMARKS.
# The default suite never reads them; it writes its problems with jaxpne.problems.generators.
def _ipc_folder() -> Path:
    if os.environ.get("JAXPNE_IPC_BENCHMARKS"):
        return Path(os.environ["JAXPNE_IPC_BENCHMARKS"])
    beside, inside = ROOT.parent / "shared" / "benchmarks", ROOT / "shared" / "benchmarks"
    return inside if not beside.is_dir() and inside.is_dir() else beside  # a checkout may carry its own


IPC_BENCHMARKS = _ipc_folder()
IPC_COUNT = 30


def ipc_problems():
    """(domain, problem) pairs of every problem under IPC_BENCHMARKS, sorted; [] when it is missing."""
    pairs = []
    for domain in sorted(IPC_BENCHMARKS.glob("*/domain.pddl")):
        for problem in sorted(domain.parent.glob("*.pddl")):
            if problem.name != "domain.pddl":
                pairs.append((domain, problem))
    return pairs


def ipc_params(pairs):
    """pytest params for IPC pairs; one failing placeholder when the folder is missing (an empty
    parameter list would make pytest skip, and a missing benchmark folder must fail under -m ipc)."""
    if not pairs:
        return [pytest.param(None, None, id="ipc-benchmarks-missing")]
    return [pytest.param(d, p, id=f"{d.parent.name}/{p.name}") for d, p in pairs]


@pytest.fixture(scope="session")
def ipc_dir():
    if not IPC_BENCHMARKS.is_dir() or not ipc_problems():
        pytest.fail(f"IPC benchmark folder not found or empty at {IPC_BENCHMARKS}: -m ipc needs the 30 IPC "
                    "problems there (../shared/benchmarks beside the checkout, or set JAXPNE_IPC_BENCHMARKS)")
    return IPC_BENCHMARKS


@pytest.fixture(scope="session")
def generated(tmp_path_factory):
    """``generated(domain, seed=0, **sizes) -> (domain file, problem file)``, written once per session."""
    from jaxpne.problems.generators import write_problem

    root = tmp_path_factory.mktemp("generated")
    written = {}

    def make(domain, seed=0, **sizes):
        key = (domain, seed, tuple(sorted(sizes.items())))
        if key not in written:
            written[key] = write_problem(domain, root / domain, seed=seed, **sizes)
        return written[key]

    return make
