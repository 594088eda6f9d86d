"""Tokens of a VRML 97 file, read lazily from a position, plus bulk numeric arrays.

The lexer never builds a token list: the parser asks for one token at a time, and the
big arrays (``point [...]``, ``coordIndex [...]``) are cut out of the text as one span and
converted by numpy, which is what makes a 100k-vertex file read in a fraction of a second.
Positions are character offsets; line and column are computed only for messages.
"""

from __future__ import annotations

import re
import warnings
from typing import NamedTuple

import numpy as np

from headmodel.errors import InputError

__all__ = ["Lexer", "Token", "VRMLWarning"]


class VRMLWarning(UserWarning):
    """Something in a VRML file was skipped (unknown node, PROTO instance, ROUTE, ...)."""


class Token(NamedTuple):
    kind: str  # 'id' 'num' 'str' '{' '}' '[' ']' '.' 'eof', 'bad' (a malformed number)
    text: str
    pos: int


# VRML 97 whitespace is exactly space, tab, CR, LF and comma (not Unicode spaces).
_SKIP = re.compile(r"(?:[ \t\r\n,]+|#[^\n\r]*)*")
_NUMBER = r"[+-]?(?:0[xX][0-9a-fA-F]+|(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?)"
_ID = r"[^\x00-\x20\"#',.\[\]\\{}\x7f0-9+\-][^\x00-\x20\"#',.\[\]\\{}\x7f]*"
_TOKEN = re.compile(rf'(?P<num>{_NUMBER})|(?P<id>{_ID})|(?P<str>"(?:[^"\\]|\\.)*")|(?P<p>[{{}}\[\].])')
# For skipping bodies: only strings, comments and brackets matter.
_BLOCK = re.compile(r'"(?:[^"\\]|\\.)*"|#[^\n\r]*|[{}\[\]]|"')
_NOT_FLOAT = re.compile(r"[^0-9eE+\-. \t\r\n]")
_NOT_INT = re.compile(r"[^0-9+\- \t\r\n]")
_ARRAY_END = re.compile(r"(?:[^\]#]++|#[^\n\r]*+)*+")
_COMMENT = re.compile(r"#[^\n\r]*")
_CLOSE = {"{": "}", "[": "]"}
# A number ends at whitespace, a comma, a comment or a bracket (VRML 97 Annex A: tokens are
# separated by whitespace; no identifier starts with a digit, sign or dot).  Anything else
# glued to it (``-34.92.4138``, ``1e``, ``1-2``, ``3abc``) makes the whole run malformed,
# instead of being read as two tokens.
_AFTER_NUMBER = frozenset(" \t\r\n,#[]{}")
_RUN = re.compile(r"[^ \t\r\n,#\[\]{}]*")


def _describe(tok: Token) -> str:
    return "end of file" if tok.kind == "eof" else repr(tok.text[:40])


class Lexer:
    """Pull tokens from ``text`` starting at ``pos``; errors carry ``path`` and line:column."""

    def __init__(self, text: str, path=None, pos: int = 0):
        self.text = text
        self.path = path
        self.pos = pos
        self._peeked: Token | None = None

    # -- positions and messages ----------------------------------------------------
    def line_col(self, pos: int) -> tuple[int, int]:
        line = self.text.count("\n", 0, pos) + 1
        return line, pos - self.text.rfind("\n", 0, pos)

    def error(self, message: str, pos: int) -> InputError:
        line, col = self.line_col(pos)
        return InputError(message, path=self.path, line=line, column=col)

    def warn(self, message: str, pos: int) -> None:
        line, col = self.line_col(pos)
        where = f"{self.path}:" if self.path is not None else ""
        warnings.warn(f"{where}{line}:{col}: {message}", VRMLWarning, stacklevel=4)

    # -- tokens ----------------------------------------------------------------------
    def peek(self) -> Token:
        if self._peeked is None:
            self._peeked = self._scan()
        return self._peeked

    def next(self) -> Token:
        tok = self.peek()
        self._peeked = None
        self.pos = tok.pos + len(tok.text)
        return tok

    def _scan(self) -> Token:
        pos = _SKIP.match(self.text, self.pos).end()
        if pos >= len(self.text):
            return Token("eof", "", len(self.text))
        m = _TOKEN.match(self.text, pos)
        if m is None:
            ch = self.text[pos]
            if ch == '"':
                raise self.error("unterminated string (no closing '\"')", pos)
            if ch in "+-.":                  # only a number starts so: '--1', '+.e5'
                return Token("bad", _RUN.match(self.text, pos).group(), pos)
            raise self.error(f"unexpected character {ch!r}", pos)
        kind = m.lastgroup
        if kind == "num" and m.end() < len(self.text) and self.text[m.end()] not in _AFTER_NUMBER:
            # the parser names it in its context ("expected a node name after DEF, found
            # '1x'"); where a number is wanted it is a malformed number
            return Token("bad", _RUN.match(self.text, pos).group(), pos)
        return Token(m.group() if kind == "p" else kind, m.group(), pos)

    def malformed(self, tok: Token, what: str) -> InputError:
        run = _RUN.match(self.text, tok.pos).group() or tok.text
        return self.error(f"malformed number {run[:40]!r} in {what} (VRML 97: [+-]digits[.digits]"
                          "[e[+-]digits], or 0x hex for integers, separated by spaces or commas)", tok.pos)

    def expect(self, kind: str, what: str) -> Token:
        tok = self.next()
        if tok.kind != kind:
            raise self.error(f"expected {what}, found {_describe(tok)}", tok.pos)
        return tok

    def expect_id(self, what: str) -> str:
        return self.expect("id", what).text

    def found(self, tok: Token) -> str:
        return _describe(tok)

    # -- skipping ----------------------------------------------------------------------
    def skip_block(self) -> None:
        """Skip a ``{...}`` or ``[...]`` whose opening bracket is the next token.

        Nested brackets, strings (which may hold brackets) and comments are honoured;
        mismatched or unclosed brackets are errors at the bracket that did not match.
        """
        open_tok = self.next()
        stack = [open_tok]
        for m in _BLOCK.finditer(self.text, open_tok.pos + 1):
            s = m.group()
            if s in ("{", "["):
                stack.append(Token(s, s, m.start()))
            elif s in ("}", "]"):
                top = stack.pop()
                if _CLOSE[top.kind] != s:
                    raise self.error(f"expected {_CLOSE[top.kind]!r} to close the {top.kind!r} "
                                     f"of line {self.line_col(top.pos)[0]}, found {s!r}", m.start())
                if not stack:
                    self.pos = m.end()
                    self._peeked = None
                    return
            elif s == '"':
                raise self.error("unterminated string (no closing '\"')", m.start())
        top = stack[-1]
        raise self.error(f"{top.kind!r} is never closed (expected {_CLOSE[top.kind]!r} before end of file)",
                         top.pos)

    # -- numbers -------------------------------------------------------------------------
    def number(self, integer: bool, what: str) -> float | int:
        tok = self.next()
        if tok.kind in ("bad", "."):
            raise self.malformed(tok, what)
        if tok.kind != "num":
            raise self.error(f"expected {what}, found {_describe(tok)}", tok.pos)
        return self._convert(tok, integer, what)

    def _convert(self, tok: Token, integer: bool, what: str):
        t = tok.text
        body = t.lstrip("+-")
        try:
            if body[:2] in ("0x", "0X"):
                if not integer:
                    raise ValueError
                v = int(body[2:], 16) * (-1 if t[0] == "-" else 1)
            else:
                v = int(t) if integer else float(t)
        except ValueError:
            kind = "an integer" if integer else "a number"
            raise self.error(f"expected {kind} in {what}, found {t!r}", tok.pos) from None
        if integer:
            if not -2**31 <= v < 2**31:
                raise self.error(f"{what}: integer {t} out of range (32-bit)", tok.pos)
            return v
        if not np.isfinite(v):
            raise self.error(f"{what}: number {t} out of range", tok.pos)
        return v

    def numbers(self, arity: int, integer: bool, what: str) -> np.ndarray:
        """An MF numeric value: ``[ ... ]`` in bulk, or one unbracketed ``arity``-tuple.

        returns (n, arity) float64 or (n,) int64 when arity == 1 and ``integer``
        """
        dtype = np.int64 if integer else np.float64
        if self.peek().kind != "[":
            vals = [self.number(integer, what) for _ in range(arity)]
            out = np.array(vals, dtype=dtype)
        else:
            out = self._bracketed(integer, what, arity)
        return out if arity == 1 else out.reshape(-1, arity)

    def _bracketed(self, integer: bool, what: str, arity: int) -> np.ndarray:
        start = self.next().pos + 1
        end = self.text.find("]", start)
        if end >= 0 and "#" in self.text[start:end]:
            end = _ARRAY_END.match(self.text, start).end()
        if end < 0 or end >= len(self.text):
            raise self.error(f"'[' of {what} is never closed (expected ']')", start - 1)
        span = self.text[start:end]
        if "#" in span:
            span = _COMMENT.sub(" ", span)
        span = span.replace(",", " ")
        out = None
        if (_NOT_INT if integer else _NOT_FLOAT).search(span) is None:
            try:
                out = np.array(span.split(), dtype=np.int64 if integer else np.float64)
            except (ValueError, OverflowError):
                out = None
            if out is not None and not self._in_range(out, integer):
                out = None
        if out is None:  # slow path: exact messages, hex integers
            out = self._tokenwise(start, end, integer, what)
        if len(out) % arity:
            raise self.error(f"{what} holds {len(out)} numbers, expected a multiple of {arity}", start - 1)
        self.pos = end + 1
        self._peeked = None
        return out

    @staticmethod
    def _in_range(a: np.ndarray, integer: bool) -> bool:
        if a.size == 0:
            return True
        if integer:
            return bool(a.min() >= -2**31 and a.max() < 2**31)
        return bool(np.isfinite(a).all())

    def _tokenwise(self, start: int, end: int, integer: bool, what: str) -> np.ndarray:
        sub = Lexer(self.text[:end], self.path, start)
        vals = []
        while (tok := sub.next()).kind != "eof":
            if tok.kind in ("bad", "."):
                raise self.malformed(tok, what)
            if tok.kind != "num":
                raise self.error(f"expected a number or ']' in {what}, found {_describe(tok)}", tok.pos)
            vals.append(sub._convert(tok, integer, what))
        return np.array(vals, dtype=np.int64 if integer else np.float64)
