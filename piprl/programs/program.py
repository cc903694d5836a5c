"""Load a program: parse, follow imports, ground every name against the vocabulary, check every declaration."""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path, PurePosixPath

from lark import Token, Tree

from piprl.programs.builtins import BUILTINS
from piprl.programs.errors import ProgramError, did_you_mean
from piprl.programs.parser import parse
from piprl.programs.vocabulary import WIN_VOCABULARY, Vocabulary

VALUE_KINDS = ("constant", "action", "factor", "feature", "proposition", "goal")
KIND_TITLES = {"constant": "Constant", "action": "Action", "factor": "Factor", "feature": "Feature",
               "proposition": "Proposition", "goal": "Goal", "policy": "Policy", "option": "Option",
               "effect": "Effect", "restriction": "ActionRestriction"}
# statements each kind of body may hold
_ALLOWED = {
    "policy": {"execute", "assign", "if_stmt", "choice"},
    "option": {"execute", "assign", "if_stmt", "choice"},
    "effect": {"reward", "cost", "prediction", "terminate", "assign", "if_stmt"},
    "restriction": {"ret", "restrict", "assign", "if_stmt"},
}
_STATEMENT_WORDS = {"execute": "Execute", "assign": "':='", "ret": "Return", "restrict": "Restrict",
                    "reward": "Reward", "cost": "Cost", "prediction": "a prediction (x' -> …)",
                    "terminate": "Terminate", "choice": "probabilistic alternatives", "if_stmt": "if"}


@dataclass(frozen=True)
class Declaration:
    """One named declaration: its kind, its parse tree and where it was written."""

    kind: str
    name: str
    node: Tree
    file: str
    lines: tuple[str, ...] = field(repr=False)

    def error(self, message: str, node: Tree | Token | None = None) -> ProgramError:
        line, col = _position(node if node is not None else self.node)
        src = self.lines[line - 1] if line and 0 < line <= len(self.lines) else None
        return ProgramError(message, self.file, line, col, src)


def _position(node) -> tuple[int | None, int | None]:
    if isinstance(node, Token):
        return node.line, node.column
    meta = getattr(node, "meta", None)
    return (getattr(meta, "line", None), getattr(meta, "column", None)) if meta is not None else (None, None)


@dataclass
class Program:
    """A grounded program: every name resolves, every statement fits its declaration.

    Build with :func:`load_program` or :func:`load_text`; evaluate with :mod:`piprl.programs.evaluator`.
    """

    declarations: dict[str, Declaration]
    vocabulary: Vocabulary
    files: tuple[str, ...]

    def get(self, name: str, kind: str | None = None) -> Declaration:
        d = self.declarations.get(name)
        if d is None or (kind is not None and d.kind != kind):
            names = [n for n, x in self.declarations.items() if kind is None or x.kind == kind]
            what = KIND_TITLES.get(kind, "declaration") if kind else "declaration"
            raise ProgramError(f"no {what} named {name!r}{did_you_mean(name, names)}", self.files[0])
        return d

    def names(self, kind: str) -> list[str]:
        return [n for n, d in self.declarations.items() if d.kind == kind]


# ------------------------------------------------------------------------------------------------ loading
MAX_PROGRAM_BYTES = 256 * 1024  # one program file, and each file it imports
MAX_DEPENDENCY_DEPTH = 100  # declarations defined through one another, e.g. Feature a1 := a2, a2 := a3, …


def _read_program_file(path: Path, file: str) -> str:
    """A program file's text: a regular file of at most ``MAX_PROGRAM_BYTES``, UTF-8."""
    if not path.is_file():  # follows symlinks; refuses FIFOs, devices and folders, which would hang or never end
        raise ProgramError(f"cannot read the program: {path} is not a regular file", file)
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_PROGRAM_BYTES + 1)
    except OSError as e:
        raise ProgramError(f"cannot read the program ({e})", file) from None
    if len(data) > MAX_PROGRAM_BYTES:
        raise ProgramError(f"the program is larger than {MAX_PROGRAM_BYTES // 1024} KiB", file)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ProgramError(f"the program is not UTF-8 text ({e})", file) from None


def load_program(path: str | Path, vocabulary: Vocabulary = WIN_VOCABULARY) -> Program:
    """Load, import and ground a program file (``.rlang``)."""
    path = Path(path)
    return load_text(_read_program_file(path, str(path)), str(path), vocabulary, base_dir=path.parent)


def load_bundled_program(name: str, vocabulary: Vocabulary = WIN_VOCABULARY) -> Program:
    """One of the paper's programs shipped with piprl (``piprl/programs/data``), e.g. ``"meta.rlang"``."""
    with resources.as_file(resources.files("piprl.programs") / "data") as d:
        return load_program(Path(d) / name, vocabulary)


def load_text(text: str, file: str = "<string>", vocabulary: Vocabulary = WIN_VOCABULARY,
              base_dir: Path | None = None) -> Program:
    """Parse and ground program text; imports resolve relative to ``base_dir``."""
    if len(text.encode("utf-8", errors="replace")) > MAX_PROGRAM_BYTES:
        raise ProgramError(f"the program is larger than {MAX_PROGRAM_BYTES // 1024} KiB", file)
    declarations: dict[str, Declaration] = {}
    files: list[str] = []
    _collect(text, file, base_dir, declarations, files, set(), vocabulary)
    program = Program(declarations, vocabulary, tuple(files))
    _ground(program)
    return program


def _collect(text: str, file: str, base_dir: Path | None, out: dict[str, Declaration], files: list[str],
             seen: set[Path], vocabulary: Vocabulary) -> None:
    tree = parse(text, file)
    lines = tuple(text.splitlines())
    files.append(file)
    for node in tree.children:
        if node.data == "import_stmt":
            _import(node, file, lines, base_dir, out, files, seen, vocabulary)
            continue
        name_tok = node.children[0]
        decl = Declaration(node.data, str(name_tok), node, file, lines)
        if decl.name in vocabulary:
            raise decl.error(f"{decl.name!r} is already a name the framework grounds ("
                             f"{vocabulary.get(decl.name).description}); choose another name", name_tok)
        if decl.name in BUILTINS:
            raise decl.error(f"{decl.name!r} is a built-in function; choose another name", name_tok)
        if decl.name in out:
            first = out[decl.name]
            raise decl.error(f"{decl.name!r} is declared twice (first as a {KIND_TITLES[first.kind]} in "
                             f"{first.file}:{_position(first.node)[0]})", name_tok)
        out[decl.name] = decl


def _import(node: Tree, file: str, lines, base_dir, out, files, seen, vocabulary) -> None:
    tok = node.children[0]
    target = str(tok)[1:-1]
    here = Declaration("import", target, node, file, lines)
    pure = PurePosixPath(target)
    if pure.is_absolute() or ".." in pure.parts or "\\" in target or pure.suffix != ".rlang":
        raise here.error(f"cannot import {target!r}: imports name a .rlang file beside the program "
                         "(no absolute paths, no '..')", tok)
    if base_dir is None:
        raise here.error("imports need a program loaded from a file", tok)
    path = (base_dir / pure).resolve()  # a symlink is followed to where it really points
    if path.parent != base_dir.resolve():
        raise here.error(f"cannot import {target!r}: it is a link leading outside the program's folder", tok)
    if path in seen:
        return
    seen.add(path)
    if not path.exists():
        raise here.error(f"cannot import {target!r}: no file {path.name} beside the program", tok)
    try:
        text = _read_program_file(path, str(path))
    except ProgramError as e:
        raise here.error(f"cannot import {target!r}: {e.message}", tok) from None
    _collect(text, str(path), path.parent, out, files, seen, vocabulary)


# ---------------------------------------------------------------------------------------------- grounding
def _ground(program: Program) -> None:
    for decl in program.declarations.values():
        _Grounder(program, decl).check()
    _check_cycles(program)


class _Grounder:
    """Checks one declaration: names resolve, statements fit, references have the right kind."""

    def __init__(self, program: Program, decl: Declaration):
        self.p, self.d = program, decl
        self.locals: set[str] = set()

    def check(self) -> None:
        d = self.d
        if d.kind in VALUE_KINDS:
            self.expr(d.node.children[1])
        elif d.kind == "option":
            _, init, block, until = d.node.children
            self.expr(init)
            self.block(block, "option")
            self.expr(until)
        else:
            self.block(d.node.children[1], d.kind)

    # statements
    def block(self, block: Tree, kind: str) -> None:
        for st in block.children:
            self.statement(st, kind)

    def statement(self, st: Tree, kind: str) -> None:
        what = st.data
        if what not in _ALLOWED[kind]:
            raise self.d.error(f"{_STATEMENT_WORDS.get(what, what)} cannot appear in a {KIND_TITLES[kind]}", st)
        if what == "if_stmt":
            self.expr(st.children[0])
            self.block(st.children[1], kind)
            for clause in st.children[2:]:
                if clause.data == "elif_clause":
                    self.expr(clause.children[0])
                    self.block(clause.children[1], kind)
                else:
                    self.block(clause.children[0], kind)
        elif what == "choice":
            for alt in st.children:
                if alt.data == "inline_alternative":
                    self.statement(alt.children[0], kind)
                    self.expr(alt.children[1].children[-1])
                else:
                    self.expr(alt.children[0].children[-1])
                    self.block(alt.children[1], kind)
        elif what == "execute":
            self.execute(st)
        elif what == "assign":
            self.expr(st.children[1])
            self.locals.add(str(st.children[0]))
        elif what in ("ret", "restrict", "reward", "cost"):
            self.expr(st.children[0])
        elif what == "prediction":
            if len(st.children) == 2:
                self.value_name(st.children[0])
            self.expr(st.children[-1])
        elif what == "terminate":
            self.ref(st.children[0], ("policy",), external=True, role="terminate")

    def execute(self, st: Tree) -> None:
        target = st.children[0]
        kind = self.ref(target, ("action", "policy", "option"), external=True, role="Execute")
        for part in st.children[1:]:
            if kind != "external":
                raise self.d.error(f"only a neural (external) policy can be {part.data} by programs; "
                                   f"{target!s} is a {KIND_TITLES.get(kind, kind)}", part)
            if part.data == "restricted":
                self.ref(part.children[0], ("restriction",), role="restricted by")
            else:
                for name in part.children:
                    self.ref(name, ("effect",), role="affected by")

    # names and expressions
    def ref(self, tok: Token, kinds: tuple[str, ...], external: bool = False, role: str = "") -> str:
        name = str(tok)
        d = self.p.declarations.get(name)
        term = self.p.vocabulary.get(name)
        if d is not None and d.kind in kinds:
            return d.kind
        if external and term is not None and term.kind == "policy":
            return "external"
        wanted = " or ".join(KIND_TITLES[k] for k in kinds) + (" or a framework policy" if external else "")
        if d is not None or term is not None:
            is_a = KIND_TITLES[d.kind] if d is not None else f"framework {term.kind}"
            raise self.d.error(f"{role} needs a {wanted}, but {name!r} is a {is_a}", tok)
        known = [n for n, x in self.p.declarations.items() if x.kind in kinds]
        known += [t.name for t in self.p.vocabulary.terms if external and t.kind == "policy"]
        raise self.d.error(f"unknown name {name!r} ({role} needs a {wanted}){did_you_mean(name, known)}", tok)

    def value_name(self, tok: Token) -> None:
        name = str(tok)
        d = self.p.declarations.get(name)
        term = self.p.vocabulary.get(name)
        if name in self.locals or (d is not None and d.kind in VALUE_KINDS) or (term and term.kind == "value"):
            return
        if d is not None:
            raise self.d.error(f"{name!r} is a {KIND_TITLES[d.kind]}, not a value an expression can use", tok)
        if term is not None:
            raise self.d.error(f"{name!r} is a framework policy; use P({name})(angle) for its probability", tok)
        if name in BUILTINS:
            raise self.d.error(f"{name!r} is a function; call it as {name}(…)", tok)
        known = [*self.locals, *(n for n, x in self.p.declarations.items() if x.kind in VALUE_KINDS),
                 *(t.name for t in self.p.vocabulary.terms if t.kind == "value")]
        raise self.d.error(f"unknown name {name!r}{did_you_mean(name, known)}", tok)

    def expr(self, node) -> None:
        if isinstance(node, Token):
            return
        what = node.data
        if what == "name":
            self.value_name(node.children[0])
        elif what == "call":
            fn = node.children[0]
            if str(fn) not in BUILTINS:
                if str(fn).startswith("_"):
                    raise self.d.error(f"{fn!s}: programs cannot reach Python; only the built-in functions "
                                       f"({', '.join(sorted(BUILTINS))}) can be called", fn)
                raise self.d.error(f"unknown function {fn!s}(){did_you_mean(str(fn), BUILTINS)}", fn)
            for arg in node.children[1:]:
                self.expr(arg)
        elif what == "size":
            self.ref(node.children[1], ("restriction",), role="#")
        elif what == "policy_prob":
            term = self.p.vocabulary.get(str(node.children[0]))
            if term is None or term.kind != "policy":
                known = [t.name for t in self.p.vocabulary.terms if t.kind == "policy"]
                raise self.d.error(f"P(…)(…) needs a framework policy, not {node.children[0]!s}"
                                   f"{did_you_mean(str(node.children[0]), known)}", node.children[0])
            of = node.children[1]
            if of.data == "name" and self.p.declarations.get(str(of.children[0])) is not None \
                    and self.p.declarations[str(of.children[0])].kind == "restriction":
                self.ref(of.children[0], ("restriction",), role="P(…)(…)")  # the policy's mass on its set
            else:
                self.expr(of)
        else:
            for child in node.children:
                self.expr(child)


def _check_cycles(program: Program) -> None:
    """A Policy executing itself (directly or not), or a Feature defined by itself, would never end."""
    kinds = {n: d.kind for n, d in program.declarations.items()}

    def mentions(d: Declaration) -> set[str]:
        body = Tree("body", d.node.children[1:])
        return {str(t) for t in body.scan_values(lambda v: isinstance(v, Token) and v.type == "NAME")
                if str(t) in kinds}

    graph = {n: sorted(mentions(d)) for n, d in program.declarations.items()}
    depth: dict[str, int] = {}  # longest chain of declarations below each one, once known
    for root in graph:  # depth-first without recursion: a chain of 1,000 Features must not overflow the stack
        if root in depth:
            continue
        chain, todo = [root], [iter(graph[root])]
        while todo:
            m = next(todo[-1], None)
            if m is None:
                n = chain.pop()
                todo.pop()
                depth[n] = 1 + max((depth[k] for k in graph[n]), default=0)
                if depth[n] > MAX_DEPENDENCY_DEPTH:
                    raise program.declarations[n].error(
                        f"{n!r} is defined through more than {MAX_DEPENDENCY_DEPTH} declarations in a chain")
                continue
            if m in chain:
                loop = [*chain[chain.index(m):], m]
                raise program.declarations[chain[-1]].error(
                    f"{' -> '.join(loop)}: a declaration cannot depend on itself")
            if m not in depth:
                chain.append(m)
                todo.append(iter(graph[m]))
