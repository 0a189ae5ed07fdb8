"""Generators of classic STRIPS domains: the project's own PDDL, sizes as parameters, seeded instances.

    from jaxpne.problems.generators import GENERATORS, write_problem
    domain_file, problem_file = write_problem("logistics", "tasks/", cities=3, packages=4, seed=1)

Each domain module holds ``DOMAIN`` (the domain's PDDL text), ``SIZES`` (the size parameters and their
defaults) and ``problem(**sizes, seed=0)`` (a problem's PDDL text). The same sizes and seed give the
same text byte for byte. The tests use them so that the default suite needs no benchmark files.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Callable

from jaxpne.core.errors import PlanningInputError
from jaxpne.core.inputs import OutputFiles
from jaxpne.problems.generators import blocksworld, gripper, logistics, miconic, visitall


@dataclass(frozen=True)
class Generator:
    name: str
    domain: str  # PDDL text of the domain
    sizes: dict  # size parameter -> default
    make_problem: Callable[..., str]  # (**sizes, seed) -> PDDL text of a problem

    def problem(self, seed: int = 0, **sizes) -> str:
        where = f"{self.name} generator"
        unknown = sorted(set(sizes) - set(self.sizes))
        if unknown:
            raise PlanningInputError(f"no size {unknown[0]!r}; its sizes: "
                                     + ", ".join(f"{k} (default {v})" for k, v in self.sizes.items()), where)
        try:
            return self.make_problem(**sizes, seed=seed)
        except PlanningInputError as e:
            raise PlanningInputError(e.detail, where) from None

    def problem_stem(self, seed: int = 0, **sizes) -> str:
        full = {**self.sizes, **sizes}
        return f"{self.name}-" + "-".join(f"{k}{full[k]}" for k in self.sizes) + f"-s{seed}"


def _generator(module: ModuleType, name: str) -> Generator:
    return Generator(name, module.DOMAIN, dict(module.SIZES), module.problem)


GENERATORS: dict[str, Generator] = {g.name: g for g in (
    _generator(blocksworld, "blocksworld"),
    _generator(gripper, "gripper"),
    _generator(logistics, "logistics"),
    _generator(miconic, "miconic"),
    _generator(visitall, "visitall"),
)}


def get_generator(domain: str) -> Generator:
    if domain not in GENERATORS:
        raise PlanningInputError(f"unknown domain {domain!r}; generators: {', '.join(GENERATORS)}", "generate")
    return GENERATORS[domain]


def write_problem(domain: str, out_dir: str | Path, seed: int = 0, **sizes) -> tuple[Path, Path]:
    """Write ``OUT_DIR/domain.pddl`` and ``OUT_DIR/<domain>-<sizes>-s<seed>.pddl``; returns both paths.

    Several problems of one domain can share a folder: the domain file is the same text each time.
    """
    gen = get_generator(domain)
    text = gen.problem(seed=seed, **sizes)  # checks the sizes before anything is written
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise PlanningInputError("output path exists and is not a folder", str(out))
    domain_file, problem_file = out / "domain.pddl", out / f"{gen.problem_stem(seed, **sizes)}.pddl"
    with OutputFiles() as files:
        files.write_text(domain_file, gen.domain, "--out")
        files.write_text(problem_file, text, "--out")
    return domain_file, problem_file


def parse_sizes(items: list[str]) -> dict[str, int]:
    """``["balls=4", "rooms=3"]`` -> ``{"balls": 4, "rooms": 3}`` (the CLI's ``--size NAME=N``)."""
    sizes = {}
    for item in items:
        name, eq, value = item.partition("=")
        if not eq or not name or not value.strip().lstrip("-").isdigit():
            raise PlanningInputError(f"{item!r}: expected NAME=INTEGER, e.g. --size balls=4", "--size")
        sizes[name.strip()] = int(value)
    return sizes
