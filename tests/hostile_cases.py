"""The hostile input table: every kind of bad input, for every sub-command, with what must come back.

Used by ``test_hostile.py`` (numbers, task arguments, output paths) and ``test_hostile_files.py``
(input files and scenes). A case is ``(id, argv, exit code, words)``: the words must all appear in
the output (the file or parameter named, and what is wrong), and no traceback may. ``{name}`` in an
argument is a file of :func:`build_inputs`. ``stdin`` cases give the text fed to standard input.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from jaxpne.core.errors import EXIT_BAD_INPUT, EXIT_INVALID_PLAN, EXIT_NO_PLAN, EXIT_OK
from helpers import BEARING1_PLAN

DATA = Path(__file__).parent / "data"
SCENE = Path(__file__).resolve().parent.parent / "kinematics" / "data" / "bearing_cell.toml"
BAD, OK, NO_PLAN, INVALID = EXIT_BAD_INPUT, EXIT_OK, EXIT_NO_PLAN, EXIT_INVALID_PLAN

MINI_PLAN = "(pickup a)\n(stack a b)\n(paint c)\n"
B1_PLAN_TEXT = "".join(f"{line}\n" for line in BEARING1_PLAN)  # the plan file of helpers.BEARING1_PLAN

# A domain whose one schema has 4 parameters over 60 objects: 60**4 = 12,960,000 possible actions.
EXPLODING_DOMAIN = """(define (domain wide) (:requirements :strips :typing)
  (:types node) (:predicates (seen ?a - node) (lit ?a - node))
  (:action look :parameters (?a ?b ?c ?d - node) :precondition (lit ?a) :effect (seen ?d)))
"""
# The lifted bound of look is 60^4 = 12,960,000 (lit is fluent, so nothing bounds it), but relaxed
# reachability grounds one action: only n0 is ever lit.
LOOSE_DOMAIN = """(define (domain loose) (:requirements :strips :typing)
  (:types node) (:predicates (seen ?a - node) (lit ?a - node))
  (:action look :parameters (?a ?b ?c ?d - node) :precondition (and (lit ?a) (lit ?b) (lit ?c) (lit ?d))
    :effect (and (seen ?d) (not (lit ?a)))))
"""
LOOSE_PROBLEM = ("(define (problem loose-60) (:domain loose) (:objects "
                 + " ".join(f"n{i}" for i in range(60)) + " - node)\n  (:init (lit n0))\n  (:goal (seen n0)))\n")
EXPLODING_PROBLEM = ("(define (problem wide-60) (:domain wide) (:objects "
                     + " ".join(f"n{i}" for i in range(60)) + " - node)\n  (:init "
                     + " ".join(f"(lit n{i})" for i in range(60)) + ")\n  (:goal (seen n1)))\n")


@dataclass(frozen=True)
class Case:
    id: str
    argv: tuple[str, ...]
    exit_code: int
    words: tuple[str, ...]
    stdin: str | None = None
    kind: str = ""  # what the issue lists it under (for the before/after count)


def case(id, argv, exit_code, *words, stdin=None, kind=""):
    return Case(id, tuple(argv.split()) if isinstance(argv, str) else tuple(argv), exit_code, words, stdin, kind)


def build_inputs(root: Path) -> dict[str, str]:
    """Write every input the cases name into ``root``; returns ``{name: path}``."""
    root.mkdir(parents=True, exist_ok=True)
    domain, problem = (DATA / "mini-domain.pddl").read_text(), (DATA / "mini-problem.pddl").read_text()
    scene = SCENE.read_text()
    files = {
        "domain": domain, "problem": problem, "plan": MINI_PLAN,
        "domain_latin1": domain.replace("(define (domain mini)", "(define (domain mini) ; caf\xe9"),
        "problem_latin1": problem.replace("(:domain mini)", "(:domain mini) ; na\xefve"),
        "plan_latin1": MINI_PLAN + "; r\xe9sum\xe9\n",
        "domain_bom": "\ufeff" + domain, "problem_bom": "\ufeff" + problem, "plan_bom": "\ufeff" + MINI_PLAN,
        "domain_nul": domain.replace("(:types", "\x00(:types"),
        "empty": "",
        "domain_dup": domain.replace("  (:action paint", "  (:action pickup\n    :parameters (?x - block)\n"
                                     "    :effect (painted ?x))\n  (:action paint"),
        "domain_loose": LOOSE_DOMAIN, "problem_loose": LOOSE_PROBLEM,
        "domain_repeated_param": domain.replace("    :parameters (?x - block ?y - block)\n",
                                                "    :parameters (?x ?x - block)\n"),
        "domain_pred_twice": domain.replace("(holding ?x - block) (handempty)",
                                            "(holding ?x - block) (handempty)\n               (clear ?x ?y - block)"),
        "domain_cycle": domain.replace("(:types block - object table)", "(:types block - table table - block)"),
        "problem_clash": problem.replace("(:objects a b c - block)", "(:objects a b c - block floor - block)"),
        "domain_wide": EXPLODING_DOMAIN, "problem_wide": EXPLODING_PROBLEM,
        "plan_json_indices": '{"task": "mini-1", "solved": true, "plan": [0, 5, 9]}',
        "plan_json_unsolved": '{"task": "mini-1", "solved": false, "reason": "node_limit", "plan": []}',
        "plan_json_broken": '{"plan": ["(pickup a)",\n  ]',
        "plan_json_names": '{"plan": ["(pickup a)", "(stack a b)", "(paint c)"], "plan_indices": [0, 5, 9]}',
        "plan_garbage": "(pickup a)\nstack a b\n",
        "plan_unknown": "(pickup a)\n(fly a)\n",
        "plan_invalid": "(stack a b)\n",
        "b1_plan": B1_PLAN_TEXT,
        "b1_plan_json": '{"task": "bearing-inspection-1", "num_subgoals": 6, "plan": '
                        + str(BEARING1_PLAN).replace("'", '"') + "}",
        "replay_huge_b": '{"task": "bearing-inspection-100000", "plan": [0, 1]}',
        "plan_huge_line": "(pickup " + "a" * 200_000 + ")\n",  # a 200 KB line: named, not echoed
        "plan_huge_garbage": "pickup " + "a " * 100_000 + "\n",
        "b1_plan_invalid": B1_PLAN_TEXT.replace("(pick-top r1 be1 t1-s1)\n", ""),
        "replay_b10": '{"task": "bearing-inspection-10", "plan": ["(pick-top r1 be1 t1-s1)"]}',
        "scene_bad_toml": scene.replace('name = "bearing-cell"', 'name = "bearing-cell'),
        "scene_no_bearing": scene.replace("[bearing]", "[bearing_x]"),
        "scene_grippers_int": 'name = "x"\ngrippers = 5\n' + scene.split("# --- robots")[0].split('name = "bearing-cell"')[1],
        "scene_nan": scene.replace("xyz = [-0.35, 0.0, 0.0]", "xyz = [nan, 0.0, 0.0]"),
        "scene_inf": scene.replace("first_spot = [-0.65, -0.05, 0.0]", "first_spot = [-0.65, inf, 0.0]"),
        "scene_string": scene.replace("spacing = [0.0, 0.08, 0.0]", 'spacing = [0.0, "wide", 0.0]', 1),
        "scene_short": scene.replace("spacing = [0.0, 0.08, 0.0]", "spacing = [0.08]", 1),
        "scene_negative": scene.replace("outer_diameter = 0.072", "outer_diameter = -0.072"),
        "scene_gripper_type": scene.replace('gripper = "small"', "gripper = 3"),
        "scene_blank": "\n\n  \n",
        **detections_files(),
    }
    out = {}
    for name, text in files.items():
        path = root / (name + (".toml" if name.startswith("scene") else ".json" if "json" in name or name.startswith(("replay", "det_"))
                               else ".plan" if "plan" in name else ".pddl"))
        data = text.encode("latin-1") if "latin1" in name else text.encode("utf-8")
        path.write_bytes(data)
        out[name] = str(path)
    (root / "scene_latin1.toml").write_bytes(scene.replace('"bearing-cell"', '"cell caf\xe9"').encode("latin-1"))
    out["scene_latin1"] = str(root / "scene_latin1.toml")
    (root / "folder").mkdir(exist_ok=True)
    out["folder"] = str(root / "folder")
    loop = root / "loop.pddl"
    if not os.path.lexists(loop):
        os.symlink(loop, loop)
    out["loop"] = str(loop)
    out["missing"] = str(root / "missing.pddl")
    out["missing_dir_file"] = str(root / "no-such-folder" / "out.plan")
    out["devnull"] = "/dev/null"
    (root / "a_file").write_text("x")
    out["a_file"] = str(root / "a_file")
    out["under_file"] = str(root / "a_file" / "out")
    out["out_dir"] = str(root / "out")
    out["det_out"] = str(root / "det-out.json")
    return out


def _detections(entries: list[str]) -> str:
    """A detections file (docs/motion.md) with one entry per line: entry k is on line 5 + k."""
    return ('{"format": "jaxpne-detections-1",\n "scene": "bearing-cell",\n "frame": "world",\n "detections": [\n  '
            + ",\n  ".join(entries) + "\n ]}\n")


DET_BE1 = '{"bearing": "be1", "position": [-0.648, -0.051, 0.0165], "axis": [0, 0, 1], "sigma_m": 0.0001}'
DET_BE2 = '{"bearing": "be2", "position": [0.651, -0.049, 0.0165], "axis": [0, 0, 1], "sigma_m": 0.0001}'


def detections_files() -> dict[str, str]:
    """Detections files for ``--detections``: ``det_b1`` / ``det_b2`` fit the bearing task's default
    placement (each bearing a millimetre or two off its spot), the others are broken in one way."""
    b2 = _detections([DET_BE1, DET_BE2])
    return {
        "det_b1": _detections([DET_BE1]), "det_b2": b2,
        "det_bad_json": b2.replace('"be2",', '"be2"'),
        "det_nan": b2.replace("[0.651, -0.049", "[0.651, NaN"),
        "det_string": b2.replace("[0.651, -0.049", '[0.651, "left"'),
        "det_short": b2.replace("[0.651, -0.049, 0.0165]", "[0.651, -0.049]"),
        "det_no_axis": b2.replace('"axis": [0, 0, 1], "sigma_m": 0.0001}\n', '"sigma_m": 0.0001}\n'),
        "det_axis_zero": b2.replace('"axis": [0, 0, 1], "sigma_m": 0.0001}\n', '"axis": [0, 0, 0], "sigma_m": 0.0001}\n'),
        "det_sigma_negative": b2.replace('"sigma_m": 0.0001}\n', '"sigma_m": -0.001}\n'),
        "det_twice": b2.replace('"be2"', '"be1"'),
        "det_unknown_key": b2.replace('"sigma_m": 0.0001}\n', '"sigma_m": 0.0001, "colour": "red"}\n'),
        "det_format": b2.replace("jaxpne-detections-1", "jaxpne-detections-0"),
        "det_other_scene": b2.replace('"scene": "bearing-cell"', '"scene": "other-cell"'),
        "det_be3": _detections([DET_BE1, DET_BE2, DET_BE2.replace("be2", "be3").replace("0.651, -0.049", "0.65, 0.03")]),
        "det_off_table": b2.replace("[0.651, -0.049", "[0.95, -0.049"),
        "det_floating": b2.replace("[0.651, -0.049, 0.0165]", "[0.651, -0.049, 0.2]"),
        "det_far": _detections([DET_BE1.replace("-0.648, -0.051", "-0.65, 0.6")]),
    }


def resolve(c: Case, inputs: dict[str, str]) -> list[str]:
    return [a.format(**inputs) for a in c.argv]


def run_in_process(c: Case, inputs: dict[str, str], capsys, monkeypatch) -> tuple[int, str]:
    """Run a case through ``jaxpne.cli.main``; returns ``(exit code, stdout + stderr)``."""
    import io
    import sys

    from jaxpne.cli import main

    if c.stdin is not None:
        data = Path(inputs[c.stdin]).read_bytes()
        monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(data), encoding="utf-8"))
    code = main(resolve(c, inputs))
    captured = capsys.readouterr()
    return code, captured.out + captured.err


def check_case(c: Case, inputs: dict[str, str], code: int, output: str) -> None:
    assert "Traceback" not in output, output
    assert code == c.exit_code, f"exit code {code}, expected {c.exit_code}:\n{output}"
    for word in c.words:
        word = word.format(**inputs)
        assert word in output, f"{word!r} not in:\n{output}"


MINI = "{domain} {problem}"
FAST = "--engine reference --max-nodes 200"

NUMBER_CASES = [
    # plan: search settings
    case("plan-beta-negative", "plan --bearings 1 --beta -1", BAD, "--beta", "0 to", kind="traceback"),
    case("plan-beta-huge", "plan --bearings 1 --beta 10000000000", BAD, "--beta", "got 10000000000", kind="traceback"),
    case("plan-beta-word", "plan --bearings 1 --beta five", BAD, "--beta", "'five'"),
    case("plan-beta-float", "plan --bearings 1 --beta 2.5", BAD, "--beta", "'2.5'"),
    case("plan-c-nan", f"plan {MINI} --c nan --max-nodes 100", BAD, "--c", "finite", kind="hang"),
    case("plan-c-inf", f"plan {MINI} --c inf --max-nodes 100", BAD, "--c", "finite", kind="hang"),
    case("plan-c-negative", f"plan {MINI} --c -1", BAD, "--c", "from 0"),
    case("plan-kappa-nan", f"plan {MINI} --kappa nan", BAD, "--kappa", "finite", kind="wrong"),
    case("plan-kappa-inf", f"plan {MINI} --kappa inf", BAD, "--kappa", "finite"),
    case("plan-kappa-negative", f"plan {MINI} --kappa -2", BAD, "--kappa", "from 0"),
    case("plan-max-nodes-zero", f"plan {MINI} --max-nodes 0", BAD, "--max-nodes", "from 1", kind="traceback"),
    case("plan-max-nodes-negative", f"plan {MINI} --max-nodes -5", BAD, "--max-nodes", "from 1", kind="traceback"),
    case("plan-max-nodes-1e12", f"plan {MINI} --max-nodes 1000000000000", BAD, "--max-nodes", "got 1000000000000",
         kind="memory"),
    case("plan-max-nodes-memory", f"plan {MINI} --max-nodes 2000000000", BAD, "--max-nodes", "need about", "available",
         kind="memory"),
    case("plan-seed-negative", f"plan {MINI} --seed -1", BAD, "--seed", "from 0", kind="traceback"),
    case("plan-seed-2-32", f"plan {MINI} --seed 4294967296", BAD, "--seed", "4,294,967,295", kind="traceback"),
    case("plan-bearings-zero", "plan --bearings 0", BAD, "--bearings", ">= 1", kind="traceback"),
    case("plan-bearings-negative", "plan --bearings -3", BAD, "--bearings", ">= 1", kind="traceback"),
    case("plan-bearings-100000", "plan --bearings 100000", BAD, "--bearings", "holds at most 9", kind="hang"),
    case("plan-bearings-10", "plan --bearings 10", BAD, "--bearings", "holds at most 9"),
    case("plan-max-ground-zero", f"plan {MINI} --max-ground-actions 0", BAD, "--max-ground-actions", "from 1"),
    # ground
    case("ground-bearings-zero", "ground --bearings 0", BAD, "--bearings", "from 1", kind="traceback"),
    case("ground-bearings-negative", "ground --bearings -1", BAD, "--bearings", "from 1", kind="traceback"),
    case("ground-bearings-absurd", "ground --bearings 100000", BAD, "--bearings", "to 200", kind="hang"),
    case("ground-branching-negative", "ground --bearings 1 --branching-states -5", BAD, "--branching-states",
         "from 0", kind="wrong"),
    case("ground-branching-huge", "ground --bearings 1 --branching-states 100000000000", BAD, "--branching-states"),
    case("ground-branching-zero-ok", f"ground {MINI} --branching-states 0", OK, "ground actions"),
    # bearings
    case("bearings-zero", "bearings 0 --out {out_dir}", BAD, "argument B", "from 1", kind="traceback"),
    case("bearings-negative", "bearings -2 --out {out_dir}", BAD, "argument B", kind="traceback"),
    case("bearings-absurd", "bearings 100000 --out {out_dir}", BAD, "argument B", "to 200"),
    case("bearings-word", "bearings many", BAD, "argument B", "'many'"),
    # ik
    case("ik-bearings-zero", "ik --bearings 0", BAD, "--bearings", ">= 1", kind="traceback"),
    case("ik-bearings-negative", "ik --bearings -4", BAD, "--bearings", ">= 1", kind="traceback"),
    case("ik-bearings-100000", "ik --bearings 100000", BAD, "--bearings", "holds at most 9", kind="hang"),
    case("ik-bearings-10", "ik --bearings 10", BAD, "--bearings", "holds at most 9"),
    # table
    case("table-bearings-zero", "table --bearings 0 --out {out_dir}", BAD, "--bearings", ">= 1", kind="traceback"),
    case("table-bearings-absurd", "table --bearings 1 100000 --out {out_dir}", BAD, "--bearings", "holds at most 9",
         kind="hang"),
    case("table-bearings-empty", "table --bearings --out {out_dir}", BAD, "--bearings", "at least one B",
         kind="traceback"),
    # replay
    case("replay-fps-huge", "replay {b1_plan} --bearings 1 --fps 100000", BAD, "--fps", "to 240", kind="hang"),
    case("replay-fps-zero", "replay {b1_plan} --bearings 1 --fps 0", BAD, "--fps", "from 1"),
    case("replay-fps-negative", "replay {b1_plan} --bearings 1 --fps -30", BAD, "--fps"),
    case("replay-bearings-zero", "replay {b1_plan} --bearings 0", BAD, "--bearings", ">= 1", kind="traceback"),
    case("replay-bearings-100000", "replay {b1_plan} --bearings 100000", BAD, "--bearings", "holds at most 9",
         kind="hang"),
    case("replay-file-names-huge-b", "replay {replay_huge_b}", BAD, "replay_huge_b.json", "b = 100000",
         "at most 9", kind="hang"),
    case("replay-file-names-b10", "replay {replay_b10}", BAD, "replay_b10.json", "at most 9"),
    case("replay-no-bearings", "replay {b1_plan}", BAD, "b1_plan.plan", "--bearings"),
    # a 200 KB plan line: the message names it, cut short ("characters left out"); see LONG_INPUT_CASES
    case("validate-huge-plan-line", "validate {domain} {problem} {plan_huge_line}", BAD, "plan_huge_line.plan:1",
         "characters left out", "is not a ground action"),
    case("validate-huge-garbage-line", "validate {domain} {problem} {plan_huge_garbage}", BAD,
         "plan_huge_garbage.plan:1", "characters left out", "not a ground action"),
    case("replay-huge-plan-line", "replay {plan_huge_line} --bearings 1", BAD, "plan_huge_line.plan",
         "characters left out"),
]
LONG_INPUT_CASES = ("validate-huge-plan-line", "validate-huge-garbage-line", "replay-huge-plan-line")

TASK_CASES = [
    case("plan-no-task", "plan", BAD, "DOMAIN PROBLEM", "--bearings", kind="wrong"),
    case("plan-one-file", "plan {domain}", BAD, "DOMAIN PROBLEM", "only", kind="wrong"),
    case("plan-files-and-bearings", f"plan {MINI} --bearings 1", BAD, "not both", kind="wrong"),
    case("ground-no-task", "ground", BAD, "DOMAIN PROBLEM", kind="wrong"),
    case("ground-files-and-bearings", f"ground {MINI} --bearings 2", BAD, "not both", kind="wrong"),
    case("validate-missing-plan-arg", "validate {domain} {problem}", BAD, "plan"),
    case("no-subcommand", "", BAD, "command"),
    case("unknown-subcommand", "fly", BAD, "invalid choice"),
    case("plan-unknown-engine", f"plan {MINI} --engine gpu", BAD, "--engine", "invalid choice"),
    # correct results on tiny tasks (the same checks: exit code, no traceback, the words)
    case("plan-mini-ok", f"plan {MINI} {FAST}", OK, "plan (", "(paint c)"),
    case("plan-mini-node-limit", f"plan {MINI} --engine reference --max-nodes 2", NO_PLAN, "node limit"),
    case("ground-mini-ok", f"ground {MINI} --json", OK, '"ground_actions"'),
    case("validate-mini-ok", "validate {domain} {problem} {plan}", OK, "valid plan of length 3"),
    case("validate-mini-invalid", "validate {domain} {problem} {plan_invalid}", INVALID, "step 1", "(stack a b)"),
]

OUTPUT_CASES = [
    case("plan-out-folder", f"plan {MINI} {FAST} --plan-out {{folder}}", BAD, "--plan-out", "is a folder",
         kind="traceback"),
    case("plan-out-missing-folder", f"plan {MINI} {FAST} --plan-out {{missing_dir_file}}", BAD, "--plan-out",
         "does not exist", kind="traceback"),
    case("plan-out-under-file", f"plan {MINI} {FAST} --plan-out {{under_file}}", BAD, "--plan-out", "not a folder",
         kind="traceback"),
    case("plan-out-before-search", "plan --bearings 9 --plan-out {missing_dir_file}", BAD, "--plan-out",
         "does not exist", kind="traceback"),
    case("bearings-out-is-file", "bearings 1 --out {a_file}", BAD, "--out", "not a folder", kind="traceback"),
    case("bearings-out-under-file", "bearings 1 --out {under_file}", BAD, "--out", "not a folder", kind="traceback"),
    case("table-out-is-file", "table --bearings 1 --out {a_file}", BAD, "--out", "not a folder"),
    case("replay-html-folder", "replay {b1_plan} --bearings 1 --html {folder}", BAD, "--html", "is a folder"),
    case("replay-html-missing-folder", "replay {b1_plan} --bearings 1 --html {missing_dir_file}", BAD, "--html",
         "does not exist"),
]


def _file_cases(sub: str, argv: str, slot: str) -> list[Case]:
    """The same broken file in one input slot of one sub-command (``{X}`` in ``argv`` is the slot)."""
    name = {"domain": "domain", "problem": "problem", "plan": "plan"}[slot]
    rows = [
        ("latin1", f"{name}_latin1", "not UTF-8", "traceback"), ("folder", "folder", "is a folder", "smaller"),
        ("devnull", "devnull", "is a device", "smaller"), ("loop", "loop", "symbolic link loop", "smaller"),
        ("missing", "missing", "no such file", ""),
    ]
    out = []
    for label, file, words, kind in rows:
        a = argv.replace("{X}", "{" + file + "}")
        out.append(case(f"{sub}-{slot}-{label}", a, BAD, "{" + file + "}", words, kind=kind))
    return out


FILE_CASES = (
    _file_cases("ground", "ground {X} {problem}", "domain")
    + _file_cases("ground", "ground {domain} {X}", "problem")
    + _file_cases("plan", f"plan {{X}} {{problem}} {FAST}", "domain")
    + _file_cases("validate", "validate {domain} {problem} {X}", "plan")
    + _file_cases("replay", "replay {X} --bearings 1", "plan")
    + [
        case("validate-domain-latin1", "validate {domain_latin1} {problem} {plan}", BAD, "domain_latin1.pddl",
             "not UTF-8", kind="traceback"),
        case("plan-problem-latin1", f"plan {{domain}} {{problem_latin1}} {FAST}", BAD, "problem_latin1.pddl", ":2:",
             "not UTF-8", kind="traceback"),
        case("ground-domain-nul", "ground {domain_nul} {problem}", BAD, "domain_nul.pddl", "NUL byte"),
        case("ground-domain-empty", "ground {empty} {problem}", BAD, "empty.pddl", "syntax error"),
        case("validate-plan-empty-invalid", "validate {domain} {problem} {empty}", INVALID, "unmet goal"),
        case("ground-domain-bom", "ground {domain_bom} {problem}", OK, "ground actions", kind="smaller"),
        case("ground-problem-bom", "ground {domain} {problem_bom}", OK, "ground actions", kind="smaller"),
        case("validate-plan-bom", "validate {domain} {problem} {plan_bom}", OK, "valid plan", kind="smaller"),
        case("ground-domain-stdin", "ground - {problem}", OK, "ground actions", stdin="domain", kind="smaller"),
        case("validate-plan-stdin", "validate {domain} {problem} -", OK, "valid plan", stdin="plan", kind="smaller"),
        case("replay-plan-stdin", "replay - --bearings 1", OK, "10 steps", stdin="b1_plan", kind="smaller"),
        case("ground-both-stdin", "ground - -", BAD, "standard input", stdin="domain"),
        case("validate-two-stdin", "validate {domain} - -", BAD, "standard input", stdin="plan"),
        case("ground-duplicate-action", "ground {domain_dup} {problem}", BAD, "domain_dup.pddl:15:",
             "action pickup is defined twice", "line 7", kind="wrong"),
        case("ground-repeated-parameter", "ground {domain_repeated_param} {problem}", BAD,
             "domain_repeated_param.pddl:12:", "action stack", "parameter ?x is repeated", kind="wrong"),
        case("ground-predicate-declared-twice", "ground {domain_pred_twice} {problem}", BAD,
             "domain_pred_twice.pddl:7:", "predicate clear is declared twice", "line 5", kind="wrong"),
        case("ground-loose-bound-fits", "ground {domain_loose} {problem_loose}", OK, "1 ground actions",
             kind="smaller"),
        case("ground-type-cycle", "ground {domain_cycle} {problem}", BAD, "domain_cycle.pddl:3:", "cycle",
             kind="smaller"),
        case("ground-constant-clash", "ground {domain} {problem_clash}", BAD, "problem_clash.pddl:3:", "floor",
             "clashes with a domain constant", kind="smaller"),
        case("ground-explodes", "ground {domain_wide} {problem_wide}", BAD, "problem_wide.pddl", "12,960,000",
             "--max-ground-actions 2,000,000", "relaxed reachability reaches", kind="hang"),
        case("plan-explodes", f"plan {{domain_wide}} {{problem_wide}} {FAST}", BAD, "12,960,000",
             "--max-ground-actions", kind="hang"),
        case("validate-explodes", "validate {domain_wide} {problem_wide} {plan}", BAD, "--max-ground-actions",
             kind="hang"),
        case("validate-json-indices", "validate {domain} {problem} {plan_json_indices}", BAD,
             "plan_json_indices.json", "no action names"),
        case("validate-json-unsolved", "validate {domain} {problem} {plan_json_unsolved}", BAD, "holds no plan"),
        case("validate-json-broken", "validate {domain} {problem} {plan_json_broken}", BAD,
             "plan_json_broken.json:2:", "invalid JSON"),
        case("validate-json-names", "validate {domain} {problem} {plan_json_names}", OK, "valid plan", kind="wrong"),
        case("validate-plan-garbage", "validate {domain} {problem} {plan_garbage}", BAD, "plan_garbage.plan:2:",
             "not a ground action"),
        case("validate-plan-unknown", "validate {domain} {problem} {plan_unknown}", BAD, "plan_unknown.plan:2:",
             "(fly a)"),
        case("replay-json-plan", "replay {b1_plan_json}", OK, "10 steps"),
    ]
)

_SCENES = [
    ("bad-toml", "scene_bad_toml", "not valid TOML"), ("no-bearing", "scene_no_bearing", "lacks the key 'bearing'"),
    ("grippers-int", "scene_grippers_int", "grippers must be a table"), ("empty", "empty", "empty"),
    ("blank", "scene_blank", "empty"), ("missing", "missing", "no such file"), ("folder", "folder", "is a folder"),
    ("nan", "scene_nan", "robots.r1.xyz[0]", "finite"), ("inf", "scene_inf", "tables.t1.first_spot[1]", "finite"),
    ("string", "scene_string", "tables.t1.spacing[1]", "'wide'"), ("short", "scene_short", "tables.t1.spacing", "3 numbers"),
    ("negative", "scene_negative", "bearing.outer_diameter", "> 0"),
    ("gripper-type", "scene_gripper_type", "robots.r1.gripper", "string"),
    ("latin1", "scene_latin1", "not UTF-8"), ("devnull", "devnull", "device"), ("loop", "loop", "symbolic link loop"),
]


def _scene_cases(sub: str, argv: str) -> list[Case]:
    return [case(f"{sub}-scene-{label}", argv + " --scene {" + file + "}", BAD, "{" + file + "}", *words,
                 kind="wrong" if label in ("nan", "inf") else "traceback")
            for label, file, *words in _SCENES]


SCENE_CASES = (
    _scene_cases("ik", "ik --bearings 1")
    + _scene_cases("plan", "plan --bearings 1")
    + [case(f"plan-mini-scene-{label}", f"plan {MINI} {FAST} --scene {{{file}}}", BAD, "{" + file + "}", *words,
            kind="traceback") for label, file, *words in _SCENES[:4]]
    + [case(f"replay-scene-{label}", "replay {b1_plan} --bearings 1 --scene {" + file + "}", BAD, "{" + file + "}",
            *words, kind="traceback") for label, file, *words in _SCENES[6:10]]
)

_DETECTIONS = [  # (label, file, words): the file, its line and the field or bearing
    ("bad-json", "det_bad_json", ":6:", "invalid JSON"), ("nan", "det_nan", ":6:", "NaN"),
    ("string", "det_string", ":6:", "detections[1].position[1]", "'left'"),
    ("short", "det_short", ":6:", "detections[1].position", "3 numbers"),
    ("no-axis", "det_no_axis", ":6:", "detections[1] lacks the key 'axis'"),
    ("axis-zero", "det_axis_zero", ":6:", "detections[1].axis", "unit vector"),
    ("sigma-negative", "det_sigma_negative", ":6:", "detections[1].sigma_m", "from 0"),
    ("twice", "det_twice", ":6:", "bearing be1 is detected twice", "line 5"),
    ("unknown-key", "det_unknown_key", ":6:", "unknown key 'colour'"),
    ("format", "det_format", ":1:", "jaxpne-detections-1"),
    ("other-scene", "det_other_scene", "measured in scene 'other-cell'"),
    ("not-in-problem", "det_be3", ":7:", "be3 is detected but the problem has no bearing be3"),
    ("not-detected", "det_b1", "not detected: be2 (on t2-s1"),
    ("off-table", "det_off_table", ":6:", "be2 at (0.950, -0.049) is off table t2"),
    ("floating", "det_floating", ":6:", "be2 is not lying flat on table t2"),
    ("empty", "empty", "empty"), ("missing", "missing", "no such file"), ("folder", "folder", "is a folder"),
    ("devnull", "devnull", "is a device"), ("latin1", "plan_latin1", "not UTF-8"),
]

DETECTION_CASES = (
    [case(f"plan-detections-{label}", "plan --bearings 2 --detections {" + file + "}", BAD, "{" + file + "}", *words)
     for label, file, *words in _DETECTIONS]
    + [case(f"motion-detections-{label}", "motion {b1_plan} --bearings 1 --detections {" + file + "}", BAD,
            "{" + file + "}", *words) for label, file, *words in _DETECTIONS if label in ("nan", "missing", "format")]
    + [
        case("plan-detections-out-of-reach", "plan --bearings 1 --detections {det_far}", NO_PLAN, "{det_far}",
             "out of reach at the detected pose", "be1 at (-0.650, 0.600, 0.017) on t1-s1", "r1@t1-s1/top"),
        case("motion-detections-out-of-reach", "motion {b1_plan} --bearings 1 --detections {det_far}", NO_PLAN,
             "out of reach", "be1"),
        case("plan-detections-ok", "plan --bearings 1 --detections {det_b1}", OK, "plan (10 steps)"),
        case("localize-hide-unknown", "localize --bearings 2 --hide be7 --out {det_out}", BAD, "--hide", "'be7'"),
        case("localize-jitter-nan", "localize --bearings 1 --jitter-mm nan --out {det_out}", BAD, "--jitter-mm",
             "finite"),
        case("localize-jitter-huge", "localize --bearings 1 --jitter-mm 50 --out {det_out}", BAD, "--jitter-mm",
             "to 20"),
        case("localize-noise-negative", "localize --bearings 1 --noise-mm -1 --out {det_out}", BAD, "--noise-mm"),
        case("localize-bearings-10", "localize --bearings 10 --out {det_out}", BAD, "--bearings", "at most 9"),
        case("localize-no-out", "localize --bearings 1", BAD, "--out"),
        case("localize-out-folder", "localize --bearings 1 --out {folder}", BAD, "--out", "is a folder"),
        case("localize-out-missing-folder", "localize --bearings 1 --out {missing_dir_file}", BAD, "--out",
             "does not exist"),
        case("localize-seed-negative", "localize --bearings 1 --seed -1 --out {det_out}", BAD, "--seed"),
        case("localize-scene-nan", "localize --bearings 1 --out {det_out} --scene {scene_nan}", BAD,
             "{scene_nan}", "robots.r1.xyz[0]"),
        case("export-bearings-10", "export --bearings 10 --out {folder}", BAD, "--bearings", "at most 9"),
        case("export-out-a-file", "export --bearings 1 --out {domain}", BAD, "--out", "is not a folder"),
        case("export-ar-unknown", "export --bearings 1 --ar all --out {folder}", BAD, "--ar", "'all'"),
        case("execute-ar-unknown", "execute --bearings 1 --ar all", BAD, "--ar", "'all'"),
        case("execute-slip-nan", "execute --bearings 1 --slip nan", BAD, "--slip", "[0, 1]"),
        case("execute-slip-above-one", "execute --bearings 1 --slip 1.01", BAD, "--slip", "[0, 1]"),
        case("execute-slip-negative", "execute --bearings 1 --slip -0.5", BAD, "--slip"),
        case("execute-motion-files", "execute {domain} {problem} --motion", BAD, "--motion", "--bearings"),
        case("execute-motion-paper", "execute --bearings 1 --motion --reading paper", BAD, "--reading"),
        case("execute-motion-out-a-folder", "execute --bearings 1 --motion --out {folder}", BAD, "--out"),
        case("execute-out-without-motion", "execute --bearings 1 --out {det_out}", BAD, "--out", "--motion"),
        case("cell-bearings-10", "cell --bearings 10 --out {folder}", BAD, "--bearings", "at most 9"),
        case("cell-bearings-zero", "cell --bearings 0 --out {folder}", BAD, "--bearings"),
        case("cell-no-out", "cell --bearings 1", BAD, "--out"),
        case("cell-out-a-file", "cell --bearings 1 --out {domain}", BAD, "--out", "is not a folder"),
        case("cell-out-under-file", "cell --bearings 1 --out {under_file}", BAD, "--out", "not a folder"),
        case("cell-jitter-nan", "cell --bearings 1 --jitter-mm nan --out {folder}", BAD, "--jitter-mm", "finite"),
        case("cell-camera-seed-negative", "cell --bearings 1 --camera-seed -1 --out {folder}", BAD, "--camera-seed"),
        case("cell-reading-unknown", "cell --bearings 1 --reading many --out {folder}", BAD, "--reading", "'many'"),
        case("cell-max-nodes-zero", "cell --bearings 1 --max-nodes 0 --out {folder}", BAD, "--max-nodes"),
        case("cell-scene-nan", "cell --bearings 1 --out {folder} --scene {scene_nan}", BAD,
             "{scene_nan}", "robots.r1.xyz[0]"),
    ]
)

ALL_CASES = NUMBER_CASES + TASK_CASES + OUTPUT_CASES + FILE_CASES + SCENE_CASES + DETECTION_CASES
