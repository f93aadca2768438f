"""Where a curated mutation applies: a module, a function (by qualname) and a snippet matched by its AST.

An edit names a dotted ``module``, a ``function`` qualname inside it (``mse``, ``MpcController._update``,
``outer.<locals>.inner``; ``None`` for the module's own top-level code) and an ``original`` snippet: a Python
expression, or one or more statements. The snippet matches a node of the function's own code (not of the
functions or classes nested in it) whose ``ast.dump`` equals the snippet's; for statements, a run of
consecutive statements of one block (positions, formatting and comments aside). Formatting, comments and the function's place in its module do not
matter; a function that is no longer in the named module is looked for, by qualname, in every module of the
top-level package. The mutation replaces the source segment of the matched node (its ``lineno``,
``col_offset``, ``end_lineno``, ``end_col_offset``), so the rest of the file stays byte-identical.

A snippet matched by no node or by more than one, a function found nowhere or in several modules, or a
replacement that does not parse is a :class:`LocateError` naming the entry.
"""

from __future__ import annotations

import ast
import dataclasses
import functools
import pathlib
import textwrap

MODULE_SCOPE = "<module>"
_NESTED = (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)


class LocateError(ValueError):
    """An edit that cannot be resolved to exactly one place of the code."""


@dataclasses.dataclass(frozen=True)
class Edit:
    """Replace ``original`` by ``replacement`` in ``function`` of ``module`` (``function`` None: top-level code)."""

    module: str
    function: str | None
    original: str
    replacement: str

    @property
    def scope(self) -> str:
        return self.function or MODULE_SCOPE


@dataclasses.dataclass(frozen=True)
class Resolution:
    """Where an edit applies: the file (relative to the root), the span of the matched node(s) (1-based lines,
    0-based character columns) and the text that replaces it."""

    file: str
    module: str
    function: str
    lines: tuple[int, int]
    columns: tuple[int, int]
    start: int
    end: int
    text: str
    moved: bool = False

    def describe(self) -> str:
        where = f"{self.module}:{self.function} {self.file}:{self.lines[0]}:{self.columns[0]}-{self.lines[1]}:{self.columns[1]}"
        return where + (" (found outside the named module)" if self.moved else "")


def module_file(root: pathlib.Path, module: str) -> pathlib.Path | None:
    """The source file of dotted ``module`` under ``root``, or None."""
    base = root.joinpath(*module.split("."))
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


@functools.lru_cache(maxsize=512)
def _parse(path: pathlib.Path, mtime_ns: int, size: int) -> tuple[str, ast.Module]:
    text = path.read_text(encoding="utf-8")
    return text, ast.parse(text, filename=str(path))


def parse(path: pathlib.Path) -> tuple[str, ast.Module]:
    """The text and AST of ``path`` (cached while the file is unchanged)."""
    stat = path.stat()
    return _parse(path, stat.st_mtime_ns, stat.st_size)


def _definitions(body: list[ast.stmt], name: str) -> list[ast.AST]:
    """The defs and classes called ``name`` directly in ``body`` (also under if/try/with blocks of it)."""
    found, todo = [], list(body)
    while todo:
        node = todo.pop(0)
        if isinstance(node, _NESTED):
            if node.name == name:
                found.append(node)
            continue
        for field in ("body", "orelse", "finalbody", "handlers", "cases"):
            todo.extend(getattr(node, field, []) or [])
    return found


def find_scope(tree: ast.Module, qualname: str | None) -> list[ast.AST]:
    """The nodes defining ``qualname`` in ``tree`` (the module itself for None)."""
    if qualname in (None, MODULE_SCOPE):
        return [tree]
    scopes: list[ast.AST] = [tree]
    for part in qualname.split("."):
        if part == "<locals>":
            scopes = [s for s in scopes if isinstance(s, (ast.FunctionDef, ast.AsyncFunctionDef))]
            continue
        scopes = [d for s in scopes for d in _definitions(s.body, part)]
    return scopes


def _own_nodes(scope: ast.AST):
    """The nodes of ``scope``'s own code: not those of the defs and classes nested in it."""
    todo = list(scope.body) if isinstance(scope, (ast.Module, *_NESTED)) else [scope]
    if isinstance(scope, (ast.FunctionDef, ast.AsyncFunctionDef)):
        todo += [*scope.decorator_list, scope.args] + ([scope.returns] if scope.returns else [])
    while todo:
        node = todo.pop()
        if isinstance(node, _NESTED):
            continue
        yield node
        todo.extend(ast.iter_child_nodes(node))


def pattern(edit_id: str, snippet: str) -> tuple[str, list[ast.AST]]:
    """("expr", [node]) for an expression snippet, ("stmts", [node, …]) for statements."""
    source = textwrap.dedent(snippet).strip("\n")
    try:
        return "expr", [ast.parse(source.strip(), mode="eval").body]
    except SyntaxError:
        pass
    try:
        body = ast.parse(source).body
    except SyntaxError as err:
        raise LocateError(f"{edit_id}: the snippet {snippet!r} is neither an expression nor statements ({err.msg})") \
            from None
    if not body:
        raise LocateError(f"{edit_id}: the snippet {snippet!r} has no code")
    return "stmts", body


def same(a, b) -> bool:
    """Whether two AST values are equal as ``ast.dump`` (without positions) would show them; stops at the
    first difference."""
    if type(a) is not type(b):
        return False
    if isinstance(a, ast.AST):
        return all(same(getattr(a, f, None), getattr(b, f, None)) for f in a._fields)
    if isinstance(a, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    return a == b


def matches(scope: ast.AST, kind: str, nodes: list[ast.AST]) -> list[tuple[ast.AST, ast.AST]]:
    """(first node, last node) of every match of the pattern in ``scope``'s own code."""
    out = []
    for node in (scope, *_own_nodes(scope)):
        if kind == "expr":
            if isinstance(node, ast.expr) and same(node, nodes[0]):
                out.append((node, node))
            continue
        for field in ("body", "orelse", "finalbody"):
            block = getattr(node, field, None)
            if not isinstance(block, list) or not block or not isinstance(block[0], ast.stmt):
                continue
            for i in range(len(block) - len(nodes) + 1):
                if all(same(s, d) for s, d in zip(block[i:i + len(nodes)], nodes)):
                    out.append((block[i], block[i + len(nodes) - 1]))
    return sorted(out, key=lambda m: (m[0].lineno, m[0].col_offset))


def _offset(lines: list[str], starts: list[int], lineno: int, col_bytes: int) -> tuple[int, int]:
    """(character offset in the text, character column) of a 1-based line and a UTF-8 byte column."""
    col = len(lines[lineno - 1].encode("utf-8")[:col_bytes].decode("utf-8"))
    return starts[lineno - 1] + col, col


def _segment(text: str, first: ast.AST, last: ast.AST) -> tuple[int, int, int, int]:
    lines = text.splitlines(keepends=True)
    starts = [0]
    for line in lines:
        starts.append(starts[-1] + len(line))
    start, col0 = _offset(lines, starts, first.lineno, first.col_offset)
    end, col1 = _offset(lines, starts, last.end_lineno, last.end_col_offset)
    return start, end, col0, col1


def _indented(replacement: str, text: str, start: int) -> str:
    """``replacement`` dedented, its later lines indented as the line it starts on."""
    line_start = text.rfind("\n", 0, start) + 1
    line = text[line_start:start]
    indent = line[:len(line) - len(line.lstrip())]
    body = textwrap.dedent(replacement).strip("\n").splitlines()
    return "\n".join(body[:1] + [indent + s if s.strip() else s for s in body[1:]])


def _modules_defining(root: pathlib.Path, package: str, qualname: str) -> list[tuple[str, pathlib.Path]]:
    out = []
    for path in sorted((root / package).rglob("*.py")):
        rel = path.relative_to(root).with_suffix("")
        module = ".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)
        try:
            _, tree = parse(path)
        except SyntaxError:
            continue
        if find_scope(tree, qualname):
            out.append((module, path))
    return out


def _scope(root: pathlib.Path, edit_id: str, edit: Edit) -> tuple[str, pathlib.Path, ast.AST, bool]:
    """(module, file, scope node, whether found outside the named module)."""
    path = module_file(root, edit.module)
    if path is not None:
        scopes = find_scope(parse(path)[1], edit.function)
        if len(scopes) == 1:
            return edit.module, path, scopes[0], False
        if len(scopes) > 1:
            lines = ", ".join(str(s.lineno) for s in scopes)
            raise LocateError(f"{edit_id}: {edit.scope} is defined {len(scopes)} times in {edit.module} (lines {lines})")
    if edit.function is None:
        raise LocateError(f"{edit_id}: no module {edit.module} under {root}")
    package = edit.module.split(".")[0]
    found = _modules_defining(root, package, edit.function)
    if not found:
        raise LocateError(f"{edit_id}: no function {edit.function} in {edit.module} nor in any module of {package}")
    if len(found) > 1:
        raise LocateError(f"{edit_id}: {edit.function} is not in {edit.module} and is ambiguous: defined in "
                          + ", ".join(m for m, _ in found))
    module, path = found[0]
    scopes = find_scope(parse(path)[1], edit.function)
    if len(scopes) != 1:
        raise LocateError(f"{edit_id}: {edit.function} is defined {len(scopes)} times in {module}")
    return module, path, scopes[0], True


def resolve(root: pathlib.Path, edit_id: str, edit: Edit) -> Resolution:
    """Where ``edit`` applies in the tree at ``root`` and what replaces it; a :class:`LocateError` unless once."""
    module, path, scope, moved = _scope(root, edit_id, edit)
    kind, nodes = pattern(edit_id, edit.original)
    found = matches(scope, kind, nodes)
    where = f"{edit.scope} of {module}"
    if len(found) != 1:
        lines = "" if not found else " (lines " + ", ".join(str(a.lineno) for a, _ in found) + ")"
        raise LocateError(f"{edit_id}: the snippet {edit.original!r} matches {len(found)} nodes in {where}{lines}, "
                          "expected one")
    text = parse(path)[0]
    first, last = found[0]
    start, end, col0, col1 = _segment(text, first, last)
    replacement = _indented(edit.replacement, text, start)
    mutated = text[:start] + replacement + text[end:]
    try:
        changed = not same(ast.parse(mutated), parse(path)[1])
    except SyntaxError as err:
        raise LocateError(f"{edit_id}: the replacement {edit.replacement!r} in {where} does not parse "
                          f"({err.msg}, line {err.lineno})") from None
    if not changed:
        raise LocateError(f"{edit_id}: the replacement {edit.replacement!r} does not change the code of {where}")
    return Resolution(str(path.relative_to(root)), module, edit.scope, (first.lineno, last.end_lineno), (col0, col1),
                      start, end, replacement, moved)


def mutated_texts(root: pathlib.Path, resolutions: list[Resolution]) -> dict[str, tuple[str, str]]:
    """File → (original text, mutated text) for a mutation's resolved edits (several in one file apply together)."""
    out = {}
    for file in dict.fromkeys(r.file for r in resolutions):
        text = parse(root / file)[0]
        mutated = text
        spans = sorted((r for r in resolutions if r.file == file), key=lambda r: r.start, reverse=True)
        for a, b in zip(spans[1:], spans):
            if a.end > b.start:
                raise LocateError(f"two edits overlap in {file} (lines {a.lines} and {b.lines})")
        for r in spans:
            mutated = mutated[:r.start] + r.text + mutated[r.end:]
        out[file] = (text, mutated)
    return out
