"""Parse program text into a lark tree, turning every lark failure into a located ProgramError."""

from __future__ import annotations

import math
from functools import cache
from importlib import resources

from lark import Lark, Token, Tree
from lark.exceptions import LarkError, UnexpectedCharacters, UnexpectedEOF, UnexpectedInput
from lark.indenter import DedentError, Indenter

from piprl.programs.errors import ProgramError

_FRIENDLY = {"_NL": "end of line", "_INDENT": "an indented block", "_DEDENT": "the end of a block",
             "NAME": "a name", "NUMBER": "a number", "STRING": "a quoted file name", "COLON": "':'",
             "LPAR": "'('", "RPAR": "')'", "LSQB": "'['", "RSQB": "']'", "COMMA": "','",
             "COMP_OP": "a comparison", "ADD_OP": "'+' or '-'", "MUL_OP": "'*', '/' or '%'", "$END": "end of file"}


class _BadDedent(Exception):
    def __init__(self, line: int, column: int):
        self.line, self.column = line, column


class _ProgramIndenter(Indenter):
    NL_type = "_NL"
    OPEN_PAREN_types = ("LPAR", "LSQB")
    CLOSE_PAREN_types = ("RPAR", "RSQB")
    INDENT_type = "_INDENT"
    DEDENT_type = "_DEDENT"
    tab_len = 4

    def handle_NL(self, token):
        try:
            yield from super().handle_NL(token)
        except DedentError:
            # lark's message has no position: the bad line is the one this newline token ends on
            indent = len(token.rsplit("\n", 1)[-1])
            raise _BadDedent(token.end_line, indent + 1) from None


@cache
def _parser() -> Lark:
    grammar = (resources.files("piprl.programs") / "grammar.lark").read_text()
    return Lark(grammar, parser="lalr", postlex=_ProgramIndenter(), propagate_positions=True,
                maybe_placeholders=False)


def _describe(tokens) -> str:
    names = sorted({_FRIENDLY.get(t, f"'{t.lower()}'" if t.isupper() and not t.startswith("_") else t)
                    for t in tokens if not t.startswith("__")})
    return ", ".join(names[:8]) + (" …" if len(names) > 8 else "")


def parse(text: str, file: str = "<string>") -> Tree:
    """Parse a whole program; raises :class:`ProgramError` at the first problem."""
    lines = text.splitlines()

    def fail(message: str, line: int | None, column: int | None) -> ProgramError:
        src = lines[line - 1] if line is not None and 0 < line <= len(lines) else None
        return ProgramError(message, file, line, column, src)

    if "\t" in text.replace("\t", "", 0) and any(line.startswith("\t") for line in lines):
        bad = next(i for i, line in enumerate(lines, 1) if line.startswith("\t"))
        raise fail("indent with spaces, not tabs", bad, 1)
    try:
        tree = _parser().parse(text + "\n")
    except UnexpectedCharacters as e:
        hint = " (a comment starts with '# ', and '#name' is the size of a set)" if e.char == "#" else ""
        raise fail(f"unexpected character {e.char!r}{hint}", e.line, e.column) from None
    except UnexpectedEOF as e:
        raise fail(f"the program ends too early; expected {_describe(e.expected)}", len(lines) or 1,
                   len(lines[-1]) + 1 if lines else 1) from None
    except UnexpectedInput as e:
        tok: Token | None = getattr(e, "token", None)
        got = "end of file" if tok is None or tok.type == "$END" else (
            _FRIENDLY.get(tok.type, repr(str(tok))) if tok.type.startswith("_") else repr(str(tok)))
        expected = _describe(getattr(e, "expected", None) or getattr(e, "accepts", None) or [])
        line, col = (e.line, e.column) if e.line and e.line > 0 else (len(lines), 1)
        raise fail(f"unexpected {got}; expected {expected}", line, col) from None
    except _BadDedent as e:
        raise fail("this line's indentation matches no enclosing block", e.line, e.column) from None
    except RecursionError:
        raise fail("the program is nested too deeply", None, None) from None
    except LarkError as e:  # any other parser failure is still the language's own error
        raise fail(f"cannot parse: {e}", None, None) from None
    _refuse_deep_nesting(tree, fail)
    _refuse_ambiguous_not(tree, text, fail)
    _refuse_unreadable_numbers(tree, fail)
    return tree


MAX_NUMBER_CHARS = 40  # a literal of more digits is no measurement; one of 401 digits reads as infinity


def _refuse_unreadable_numbers(tree: Tree, fail) -> None:
    """Every number written in a program must be finite as a float: infinity and NaN never enter a decision."""
    for node in tree.iter_subtrees():
        if node.data != "number":
            continue
        tok = node.children[0]
        text = str(tok)
        value = float(text)
        if len(text) > MAX_NUMBER_CHARS or not math.isfinite(value) or (value != 0 and abs(value) < 1e-300):
            shown = text if len(text) <= 20 else f"{text[:12]}… ({len(text)} characters)"
            raise fail(f"the number {shown} is not a finite number piprl computes with (at most "
                       f"{MAX_NUMBER_CHARS} characters, magnitudes from 1e-300 to 1e300)",
                       getattr(tok, "line", None), getattr(tok, "column", None))


MAX_DEPTH = 150


def _refuse_deep_nesting(tree: Tree, fail) -> None:
    """Checking and evaluating recurse over the tree: keep it shallow enough to never exhaust the stack."""
    stack = [(tree, 1)]
    while stack:
        node, depth = stack.pop()
        if depth > MAX_DEPTH:
            meta = node.meta
            raise fail(f"the program nests more than {MAX_DEPTH} levels deep", getattr(meta, "line", None),
                       getattr(meta, "column", None))
        stack.extend((c, depth + 1) for c in node.children if isinstance(c, Tree))


def _refuse_ambiguous_not(tree: Tree, text: str, fail) -> None:
    """RLang parses ``not a and b`` as ``not (a and b)``; Python as ``(not a) and b``: demand parentheses."""
    for node in tree.iter_subtrees():
        if node.data != "not_" or not hasattr(node.meta, "end_pos"):
            continue
        rest = text[node.meta.end_pos:].lstrip(" \t")
        word = rest.split(None, 1)[0] if rest else ""
        if word in ("and", "or"):
            raise fail(f"ambiguous 'not … {word}': RLang reads it as 'not (… {word} …)'; write "
                       f"'not (a {word} b)' or '(not a) {word} b'", node.meta.line, node.meta.column)
