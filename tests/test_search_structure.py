"""The search package's structure: a pure kernel, an opt-in compilation cache, Algorithm 1 by name."""

import ast
import subprocess
import sys
from pathlib import Path

SEARCH = Path(__file__).resolve().parent.parent / "jaxpne" / "search"


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
    return names


def test_kernel_has_no_host_code():
    imports = _imports(SEARCH / "kernel.py")
    assert not {"time", "os", "numpy", "jaxpne.search.jax_search", "jaxpne.search.compile_cache"} & imports
    assert "jax.config" not in (SEARCH / "kernel.py").read_text()


def _run(code: str) -> str:
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                         cwd=SEARCH.parent.parent)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def test_compilation_cache_is_opt_in():
    # a search without the opt-in leaves jax.config alone; asking for the cache does not import JAX
    code = (
        "import sys\n"
        "from jaxpne.search.compile_cache import enable_compilation_cache\n"
        "from jaxpne.bearing import bearing_task\n"
        "from jaxpne.search import SearchConfig, run_search\n"
        "assert 'jax' not in sys.modules\n"
        "run_search(bearing_task(1), SearchConfig(beta=2, max_nodes=50), engine='jax')\n"
        "import jax\n"
        "before = jax.config.jax_compilation_cache_dir\n"
        "enable_compilation_cache('/tmp/jaxpne-test-cache-optin')\n"
        "print(before, jax.config.jax_compilation_cache_dir)\n")
    assert _run(code) == "None /tmp/jaxpne-test-cache-optin"


def test_reference_names_the_papers_routines():
    from jaxpne.search import reference

    for name in ("choose_node", "find_actions", "simulate_action", "backpropagate", "get_path"):
        doc = getattr(reference, name).__doc__
        assert "line" in doc, name
