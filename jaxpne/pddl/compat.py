"""Text rewrites that let ``pddl`` 0.5.1 parse legal PDDL it refuses as written.

Each rewrite is tagged ``WORKAROUND(pddl 0.5.1)`` with what it works around, and keeps every line
where it was (a rewrite may add text on a line, never a line), so the line numbers of later errors
point at the user's file. When the library fixes one of these, delete the rewrite and its call in
:func:`rewrite_for_parser`.
"""

from __future__ import annotations

import re

from pddl.exceptions import PDDLMissingRequirementError

from jaxpne.pddl.constructs import SUPPORTED_REQUIREMENTS


def blank_comments(text: str) -> str:
    """Comments become spaces: keyword searches never match inside them, lines and columns stay.

    (Not a workaround: jaxpne's own text searches, for error lines, must not see comments.)
    """
    return re.sub(r";[^\n]*", lambda m: " " * len(m.group()), text)


def matching_paren(text: str, open_at: int) -> int:
    """Index of the ``)`` closing the ``(`` at ``open_at`` (``len(text)`` when unbalanced)."""
    depth = 0
    for i in range(open_at, len(text)):
        depth += {"(": 1, ")": -1}.get(text[i], 0)
        if depth == 0:
            return i
    return len(text)  # unbalanced: the parser will report it


def lower_case(text: str) -> str:
    """WORKAROUND(pddl 0.5.1): its keywords are case-sensitive (IPC files write ``:INIT``, ``AND``),
    though PDDL is not. Lower-casing changes no line or column."""
    return text.lower()


def fill_empty_requirements(text: str) -> str:
    """WORKAROUND(pddl 0.5.1): ``(:requirements)`` with nothing in it (IPC 2002 depot) is legal PDDL
    the grammar refuses; it means STRIPS."""
    return re.sub(r"\(\s*:requirements\s*\)", "(:requirements :strips)", text)


def fill_optional_action_fields(text: str) -> str:
    """WORKAROUND(pddl 0.5.1): ``:precondition`` and ``:effect`` are optional in PDDL, but the parser
    crashes without them (``TypeError`` in ``action_def``): add ``(and)`` for a missing one, on the
    same line as its neighbour."""
    for m in reversed(list(re.finditer(r"\(\s*:action\b", text))):
        close = matching_paren(text, m.start())
        block = text[m.start():close]
        if ":effect" not in block:
            block += " :effect (and)"
        if ":precondition" not in block:
            block = re.sub(r":effect\b", ":precondition (and) :effect", block, count=1)
        text = text[: m.start()] + block + text[close:]
    return text


def sections_in_grammar_order(text: str) -> str:
    """WORKAROUND(pddl 0.5.1): the grammar wants ``:types`` and ``:constants`` before ``:predicates``;
    some IPC domains (rovers) declare them after. Move such a block in front of ``(:predicates``,
    flattened onto that line, and leave its newlines where it was, so every other line keeps its number."""
    for name in ("constants", "types"):
        preds = re.search(r"\(\s*:predicates\b", text)
        block = re.search(r"\(\s*:" + name + r"\b", text)
        if not preds or not block or block.start() < preds.start():
            continue
        end = matching_paren(text, block.start()) + 1
        moved = text[block.start():end]
        text = text[: block.start()] + "\n" * moved.count("\n") + text[end:]
        text = text[: preds.start()] + " ".join(moved.split()) + " " + text[preds.start():]
    return text


def root_type_as_untyped(text: str) -> str:
    """WORKAROUND(pddl 0.5.1): ``?x - object`` (what unified-planning's PDDL writer emits for untyped
    problems) is legal PDDL, but the parser rejects the root type on any term. ``- object`` means "no
    type constraint", and in ``(:types a - object)`` it is redundant, so blank it out (same length:
    columns stay). A name such as ``my-object`` is left alone (the hyphen must follow a space).

    Only where no group of another type follows in the same list: blanked in ``(?o - object ?y - yc)``
    it would give ``?o`` the type ``yc`` (IPC 2011 tidybot). There it stays, and
    :func:`object_is_a_term_type` lets the parser read it."""
    def stretch(m: re.Match) -> str:  # text between two parentheses: the rest of a list, at most
        if "object" not in m.group():
            return m.group()
        spans, other_follows = [], False
        for sep in reversed(list(re.finditer(r"(?<!\S)-\s*(object(?![\w-]))?", m.group()))):
            if sep.group(1) is None:
                other_follows = True  # a group of another type follows: blanking would retype those before
            elif not other_follows:
                spans.append(sep.span())
        return _blank_spans(m.group(), spans)

    return re.sub(r"[^()]+", stretch, text)


def object_is_a_term_type() -> None:
    """WORKAROUND(pddl 0.5.1): the domain's ``Types`` leave the root type ``object`` out of the types
    a term may have, so ``?o - object`` is refused ("types ['object'] of term ... are not in
    available types"). Where :func:`root_type_as_untyped` cannot blank it (a list such as
    ``(?o - object ?y - yc)``), count ``object`` among them: the front end reads a term of type
    ``object`` as untyped (:func:`jaxpne.pddl.frontend._tags`). Idempotent; called before every parse."""
    from pddl._validation import Types

    method = Types.__dict__["_get_all_types"]
    if getattr(method, "_jaxpne_object", False):
        return

    def _get_all_types(self):
        return method(self) | {"object"}

    _get_all_types._jaxpne_object = True
    Types._get_all_types = _get_all_types


def _type_groups(text: str):
    """The ``(:types ...)`` block as its typed groups ``(names, parent)``: ``names`` a list of
    ``(start, end, name)`` in ``text``, ``parent`` the ``(start, end, name)`` of its ``- parent`` (from
    the hyphen) or ``None`` (a last group without one). ``None`` without a block, or when the block
    holds a parenthesis (left to the parser to refuse)."""
    m = re.search(r"\(\s*:types\b", text)
    if m is None:
        return None
    close = matching_paren(text, m.start())
    if "(" in text[m.end():close]:
        return None
    tokens = [(t.start(), t.end(), t.group()) for t in re.finditer(r"[^\s()]+", text[:close])
              if t.start() >= m.end()]
    groups, names, i = [], [], 0
    while i < len(tokens):
        if tokens[i][2] == "-" and i + 1 < len(tokens):
            groups.append((names, (tokens[i][0], tokens[i + 1][1], tokens[i + 1][2])))
            names, i = [], i + 2
        else:
            names.append(tokens[i])
            i += 1
    if names:
        groups.append((names, None))
    return groups


def _blank_spans(text: str, spans) -> str:
    """``text`` with every ``(start, end)`` of ``spans`` turned into spaces (newlines kept)."""
    chars = list(text)
    for start, end in spans:
        chars[start:end] = ["\n" if c == "\n" else " " for c in text[start:end]]
    return "".join(chars)


def _names_blanked(text: str, groups, names) -> str:
    """Blank the name tokens ``names`` (from :func:`_type_groups`); a group left without a name loses
    its ``- parent`` too, so no ``- parent`` is left with nothing before it."""
    gone = {n[0] for n in names}
    spans = [n[:2] for n in names]
    spans += [parent[:2] for group, parent in groups
              if parent is not None and group and all(n[0] in gone for n in group)]
    return _blank_spans(text, spans)


def declared_root_type(text: str) -> str:
    """WORKAROUND(pddl 0.5.1): ``(:types robot cart object ...)`` (IPC 2011 tidybot) declares the root
    type ``object`` itself, which the parser refuses ("invalid name 'object': it is a keyword").
    Declared with no parent or ``- object``, it is redundant: Fast Downward's translator reads it as a
    type ``object`` below ``object``, that is the root, which every type is already below. Blank the
    name (same length: columns stay). ``object - t`` is left to the parser."""
    groups = _type_groups(text) or []
    roots = [n for names, parent in groups if parent is None or parent[2] == "object"
             for n in names if n[2] == "object"]
    return _names_blanked(text, groups, roots) if roots else text


def repeated_type_declarations(text: str) -> str:
    """WORKAROUND(pddl 0.5.1): a type declared twice in ``:types``, e.g. IPC 2006 storage's
    ``(:types hoist surface place area - object ... area crate - surface)``, is refused by the parser
    ("duplicate name 'area' in typed list ..."). Fast Downward's translator gives such a type every
    parent it is declared with, and all their ancestors: ``area`` is below ``surface`` (and ``object``).
    Where one of those parents is below (or is) every other one, that one declaration builds the same
    hierarchy: blank the name in the others (same length, lines stay; a group left empty loses its
    ``- parent``). A type with parents none of which is below the others (several inheritance, which
    the parser's hierarchy cannot hold) is left to the parser to refuse."""
    groups = _type_groups(text) or []
    declared: dict[str, list] = {}  # type -> [(name token, parent), ...] in text order
    for names, parent in groups:
        for n in names:
            declared.setdefault(n[2], []).append((n, parent[2] if parent is not None else "object"))
    parents = {t: {p for _, p in decls} for t, decls in declared.items()}

    def at_or_above(type_name: str) -> set[str]:
        seen, todo = {type_name, "object"}, [type_name]
        while todo:
            for p in parents.get(todo.pop(), ()):
                if p not in seen:
                    seen.add(p)
                    todo.append(p)
        return seen

    redundant = []
    for decls in declared.values():
        if len(decls) < 2:
            continue
        keep = next((d for d in decls if parents[d[0][2]] <= at_or_above(d[1])), None)
        if keep is not None:
            redundant += [n for n, _ in decls if n is not keep[0]]
    return _names_blanked(text, groups, redundant) if redundant else text


def root_subtypes_last(text: str) -> str:
    """WORKAROUND(pddl 0.5.1): in ``(:types a b - object c - a)`` blanking ``- object`` (see
    :func:`root_type_as_untyped`) would make ``a b`` subtypes of ``a`` (a cycle): the parser reads
    untyped names as children of the root only at the end of the list. Move every group declared
    ``- object`` to the end of the block, onto its last line (blanked where it was, newlines kept)."""
    m = re.search(r"\(\s*:types\b", text)
    if m is None:
        return text
    close = matching_paren(text, m.start())
    tokens = list(re.finditer(r"[^\s()]+", text[m.end():close]))
    spans, moved, pending, i = [], [], [], 0
    while i < len(tokens):
        if tokens[i].group() == "-" and i + 1 < len(tokens):
            if tokens[i + 1].group() == "object" and i + 2 < len(tokens):  # not already the last group
                moved += [t.group() for t in pending]
                spans.append((pending[0].start() if pending else tokens[i].start(), tokens[i + 1].end()))
            pending, i = [], i + 2
        else:
            pending.append(tokens[i])
            i += 1
    if not spans:
        return text
    body = text[m.end():close]
    for start, end in reversed(spans):
        body = body[:start] + "".join(c if c == "\n" else " " for c in body[start:end]) + body[end:]
    return text[:m.end()] + body + " " + " ".join(moved) + " " + text[close:]


def numeric_fluents_for_costs(text: str) -> str:
    """WORKAROUND(pddl 0.5.1): the parser wants ``:numeric-fluents`` for any function besides
    ``total-cost``, but ``:action-costs`` allows static cost functions such as ``(road-length ?a ?b)``
    (IPC 2008 on). Declare it for the parser where ``:action-costs`` is declared; the front end refuses
    every numeric construct that is not an action cost itself (:mod:`jaxpne.pddl.lifted_formulas`)."""
    return re.sub(r"(\(\s*:requirements\b[^)]*?):action-costs(?![\w-])",
                  lambda m: m.group() + " :numeric-fluents", text)


def rewrite_for_parser(text: str) -> str:
    """All rewrites above, in the order they must run (comments first: they may hold any keyword)."""
    text = fill_optional_action_fields(blank_comments(lower_case(text)))
    text = repeated_type_declarations(declared_root_type(sections_in_grammar_order(fill_empty_requirements(text))))
    return root_type_as_untyped(root_subtypes_last(text))


def rewrite_for_parser_only(text: str) -> str:
    """Rewrites made after the requirements were checked: they declare what only the parser needs."""
    return numeric_fluents_for_costs(text)


def undeclared_supported_requirement(err: Exception) -> str | None:
    """WORKAROUND(pddl 0.5.1): IPC files often use ``:typing`` / ``:equality`` /
    ``:negative-preconditions`` without declaring them, which the parser refuses. The requirement it
    asks for, if jaxpne supports it (then :func:`declare_requirement` and parse again).

    Also ``:action-costs``: a domain that declares ``(:functions (total-cost))`` and increases it
    without declaring the requirement (IPC 2011 floortile) is refused by the domain's validation
    ("action costs requirement is not specified, but the total-cost function is specified"), which
    names no requirement object; Fast Downward's translator reads such costs whatever is declared."""
    if isinstance(err, PDDLMissingRequirementError):
        req = str(err.requirement)
        return req if req in SUPPORTED_REQUIREMENTS else None
    if "typing requirement is not specified" in str(err):
        return ":typing"
    if "action costs requirement is not specified" in str(err):
        return ":action-costs"
    return None


def declare_requirement(text: str, req: str) -> str:
    """Add ``req`` to the ``:requirements`` clause (or add one), on the same line: lines stay put."""
    m = re.search(r"\(\s*:requirements\b", text)
    if m:
        return text[: m.end()] + f" {req}" + text[m.end():]
    m = (re.search(r"\(\s*:domain\s+[^\s()]+\s*\)", text)  # in a problem it follows (:domain ...)
         or re.search(r"\(\s*define\s*\(\s*(domain|problem)\s+[^\s()]+\s*\)", text))
    if m is None:
        return text
    return text[: m.end()] + f" (:requirements {req})" + text[m.end():]


def linear_typed_lists() -> None:
    """WORKAROUND(pddl 0.5.1): ``TypedListParser._add_typed_lists`` walks its sublist with
    ``itertools.islice(tokens, start, end)``, which steps through the ``start`` tokens before it, so a
    list that types every name on its own (``o1 - item o2 - item ...``, as generators write it) costs
    time quadratic in its length (28 s for 3*10^4 objects). Hand the library's own method the sublist
    alone, so each token is visited once. Idempotent; called before every parse."""
    from pddl.parser.typed_list_parser import TypedListParser

    method = TypedListParser.__dict__["_add_typed_lists"]
    if getattr(method, "_jaxpne_linear", False):
        return
    original = method.__func__

    def _add_typed_lists(cls, result, start_index, end_index, tokens, type_tags):
        original(cls, result, 0, end_index - start_index, tokens[start_index:end_index], type_tags)

    patched = classmethod(_add_typed_lists)
    patched._jaxpne_linear = True
    TypedListParser._add_typed_lists = patched


LARK_CACHE_FORMAT = "jaxpne-lark-tables-1"


def new_parser(parser_class):
    """A fresh ``parser_class`` (``DomainParser`` / ``ProblemParser``) whose grammar tables load from
    the project's cache (:mod:`jaxpne.core.caches`, folder ``lark``).

    WORKAROUND(pddl 0.5.1): its parsers run Lark's LALR analysis of the whole PDDL grammar on every
    construction (about 0.2-0.3 s each, a large share of a short ``jaxpne plan``). This builds the
    same parser as ``BaseParser.__init__`` does, its tables from the cache when there. Lark's own
    ``cache=`` option is not used: it stores a pickle, which runs code when read. The tables are
    Lark's ``memo_serialize`` data (dicts, lists, tuples, strings, numbers), stored as JSON and given
    back to ``Lark._load`` (what that option does after unpickling). The key is the SHA-256 of the
    grammar, the start symbol and Lark's version. The transformer is new for every parse, as in the
    library, since it keeps per-file state.
    """
    from lark import Transformer

    linear_typed_lists()
    object_is_a_term_type()

    parser = parser_class.__new__(parser_class)
    Transformer.__init__(parser)
    parser._transformer = parser_class.transformer_cls()
    allow_goal_constructs(parser._transformer)  # before Lark binds the transformer's rules
    parser._parser = _lark_parser(parser_class.start_symbol, parser._transformer)
    return parser


def allow_goal_constructs(transformer) -> None:
    """WORKAROUND(pddl 0.5.1): a problem's goal is read by a domain transformer that never sees any
    requirement, so ``forall`` / ``exists`` / ``or`` / ``imply`` in a goal are refused whatever the
    files declare (IPC psr). (The transformer is fresh per parse, so the patch stays with it.) Give that transformer the requirements jaxpne supports; the front end
    checks every goal construct itself."""
    inner = getattr(transformer, "_domain_transformer", None)
    if inner is None:
        return
    from pddl.logic.terms import Variable
    from pddl.requirements import Requirements, _extend_domain_requirements

    inner._extended_requirements = _extend_domain_requirements(
        {Requirements(r[1:]) for r in SUPPORTED_REQUIREMENTS})
    # ... and its own transformer has no rule for a quantifier's variables, and reads ``?x`` in an
    # atom as an object named "?x": both delegated to the domain transformer's rules.
    for rule in ("typed_list_variable", "type_def"):
        setattr(transformer, rule, getattr(inner, rule))
    own_atom = transformer.atomic_formula_name

    def atomic_formula_name(args):
        if not any(str(a).startswith("?") for a in args[2:-1]):
            return own_atom(args)
        atom = own_atom([a if not str(a).startswith("?") else str(a)[1:] for a in args])
        terms = [Variable(str(a)[1:]) if str(a).startswith("?") else t for a, t in zip(args[2:-1], atom.terms)]
        return type(atom)(atom.name, *terms) if hasattr(atom, "name") else type(atom)(*terms)

    transformer.atomic_formula_name = atomic_formula_name


def _lark_parser(start_symbol: str, transformer):
    import hashlib

    import lark
    from lark import Lark
    from lark.grammar import Rule
    from lark.lexer import TerminalDef
    from pddl.parser import GRAMMAR_FILE, PARSERS_DIRECTORY

    from jaxpne.core import caches

    grammar = GRAMMAR_FILE.read_text()
    key = hashlib.sha256("\0".join((LARK_CACHE_FORMAT, lark.__version__, start_symbol, grammar)).encode()).hexdigest()
    folder = caches.cache_folder("lark")
    path = folder / f"pddl-{start_symbol}-{key[:16]}.npz" if folder is not None else None
    found = caches.read_entry(path, LARK_CACHE_FORMAT, key) if path is not None else None
    if found is not None:
        try:
            return Lark.__new__(Lark)._load(found[1]["tables"], transformer=transformer)
        except Exception as err:  # noqa: BLE001 - tables Lark cannot load are a bad entry, built again
            caches.report_ignored(path, f"Lark cannot load it: {type(err).__name__}")
    options = dict(parser="lalr", import_paths=[PARSERS_DIRECTORY], start=start_symbol, transformer=transformer)
    built = Lark(grammar, **options)
    if path is not None:
        data, memo = built.memo_serialize([TerminalDef, Rule])
        # the transformer is given at each load; the import paths (Path objects) only serve the build
        data["options"] = {k: v for k, v in data["options"].items() if k not in ("transformer", "import_paths")}
        try:
            caches.write_entry(path, LARK_CACHE_FORMAT, key, {}, {"tables": {"data": data, "memo": memo}})
        except TypeError:  # a Lark whose tables hold other objects: no cache, parsed as before
            pass
    return built
