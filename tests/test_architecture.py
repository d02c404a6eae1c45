"""The package's shape: an import DAG, small files, named layouts, imports at module level."""

import ast

import pytest

from conftest import ROOT

PACKAGE = ROOT / "fwemu_drake"
MODULES = {".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__"): path
           for path in sorted(PACKAGE.rglob("*.py"))}

VECTOR_NAMES = {
    "x", "x0", "x_A", "x_A0", "x_M", "x_hat", "xdot", "x_dot", "chi", "state", "states", "start_state", "derivatives",
    "reference", "ref", "v_MC", "control", "controls", "u_A", "u_hat", "v_cmd", "intermediates", "law",
    "camera", "pose", "output", "outputs", "extended", "z", "z0", "y", "signals", "data",
}
"""Names that hold state, derivative or port vectors in this package (an integer subscript of one is a bare
layout index)."""

ALLOWED_LITERAL_SUBSCRIPTS = {"layouts"}
"""Modules that may index vectors by number: the layouts module, which defines the names."""

LAZY_IMPORT_MODULES = {"fwemu_drake.cli", "fwemu_drake.cli.live", "fwemu_drake.cli.common",
                       "fwemu_drake.cli.envelope"}
"""Modules whose functions may import: the command line's lazy subcommands."""


def _imports(module: str, tree: ast.AST) -> set[str]:
    """The package modules ``module`` imports, at any depth of its syntax tree."""
    found = set()
    package = module if MODULES[module].name == "__init__.py" else module.rsplit(".", 1)[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for alias in node.names:
                candidate = f"{target}.{alias.name}"
                found.add(candidate if candidate in MODULES else target)
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
    return {name for name in found if name in MODULES and name != module}


def _trees():
    return {module: ast.parse(path.read_text()) for module, path in MODULES.items()}


def test_the_import_graph_has_no_cycle():
    """Function-level imports included; a package's __init__ counts as importing what it imports."""
    graph = {module: _imports(module, tree) for module, tree in _trees().items()}
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(node: str) -> None:
        state[node] = 1
        path.append(node)
        for target in sorted(graph[node]):
            if state.get(target) == 1:
                cycle = path[path.index(target):] + [target]
                pytest.fail("import cycle: " + " → ".join(cycle))
            if target not in state:
                visit(target)
        path.pop()
        state[node] = 2

    for module in sorted(graph):
        if module not in state:
            visit(module)


def test_lower_layers_import_nothing_above_them():
    layers = ["layouts", "numerics", "models", "systems", "scenario", "run", "viz", "live", "analysis", "sweep", "cli"]
    rank = {name: i for i, name in enumerate(layers)}

    def layer(module: str) -> int:
        parts = module.split(".")
        return rank.get(parts[1], -1) if len(parts) > 1 else len(layers)

    graph = {module: _imports(module, tree) for module, tree in _trees().items()}
    figures = ("fwemu_drake.viz.plotting", "fwemu_drake.viz.tick_timing")  # import nothing of run/
    upward = [(module, target) for module, targets in graph.items() for target in targets
              if module != "fwemu_drake" and layer(target) > layer(module)
              and not (layer(module) == rank["run"] and target in figures)]
    assert not upward, upward


def test_no_file_is_over_600_lines():
    long = {module: n for module, path in MODULES.items() if (n := len(path.read_text().splitlines())) > 600}
    assert not long, long


def test_imports_sit_at_module_level():
    inside = []
    for module, tree in _trees().items():
        if module in LAZY_IMPORT_MODULES:
            continue
        for function in ast.walk(tree):
            if isinstance(function, (ast.FunctionDef, ast.AsyncFunctionDef)):
                inside += [f"{module}.{function.name}" for node in ast.walk(function)
                           if isinstance(node, (ast.Import, ast.ImportFrom))]
    assert not inside, inside


def _literal_index(node: ast.expr) -> bool:
    if isinstance(node, ast.Constant) and isinstance(node.value, int):
        return True
    if isinstance(node, ast.UnaryOp) and isinstance(node.operand, ast.Constant):
        return isinstance(node.operand.value, int)
    if isinstance(node, ast.Slice):
        return any(bound is not None and _literal_index(bound) for bound in (node.lower, node.upper))
    if isinstance(node, ast.Tuple):
        return _literal_index(node.elts[0]) if node.elts else False
    return False


PORT_READS = {"Eval", "CopyToVector", "get_value", "value", "EvalTimeDerivatives", "GetAtIndex"}
"""Calls that read a port, a state or its derivative: a literal subscript of their result is a bare index."""


def _bare_layout_index(node: ast.AST) -> bool:
    if not (isinstance(node, ast.Subscript) and _literal_index(node.slice)):
        return False
    value = node.value
    if isinstance(value, ast.Name):
        return value.id in VECTOR_NAMES
    return (isinstance(value, ast.Call) and isinstance(value.func, ast.Attribute)
            and value.func.attr in PORT_READS)


def test_no_bare_state_or_port_indices_outside_the_layouts_module():
    """An integer-literal subscript (``x_M[13]``, ``xdot[7:10]``, ``port.Eval(context)[0]``) of a state,
    derivative or port vector outside the layouts module fails; ``x[FW_VELOCITY]`` passes. Components of
    3-vectors and matrices (``w[0]``, ``R[:, 2]``) are not layout vectors and are not checked."""
    bare = []
    for module, tree in _trees().items():
        if module.split(".")[-1] in ALLOWED_LITERAL_SUBSCRIPTS:
            continue
        bare += [f"{MODULES[module].relative_to(ROOT)}:{node.lineno}: {ast.unparse(node)}"
                 for node in ast.walk(tree) if _bare_layout_index(node)]
    assert not bare, "\n".join(bare)


def test_the_tests_use_the_named_layouts_too():
    """The same rule over ``tests/``: a test reads ``x[QUATERNION]``, not ``x[3:7]`` (a foreign layout, such as
    Drake's ``QuadrotorPlant`` state, gets named constants in its test)."""
    bare = [f"{path.relative_to(ROOT)}:{node.lineno}: {ast.unparse(node)}"
            for path in sorted((ROOT / "tests").glob("*.py"))
            for node in ast.walk(ast.parse(path.read_text())) if _bare_layout_index(node)]
    assert not bare, "\n".join(bare)


def test_the_check_finds_bare_indices():
    """The checker itself, on code it must flag and code it must pass."""
    flagged = ast.parse("a = x_M[13] + xdot[7:10][0] + chi[0] + port.Eval(context)[0] + v.CopyToVector()[3:7]")
    passed = ast.parse("b = x_M[GIMBAL_ROLL] + w[0] + R[:, 2] + x[FW_VELOCITY] + port.Eval(context)[THRUST]")
    hits = [node for node in ast.walk(flagged) if _bare_layout_index(node)]
    misses = [node for node in ast.walk(passed) if _bare_layout_index(node)]
    assert len(hits) == 5 and not misses


MAX_FUNCTION_LINES = 80
"""The longest function outside the exceptions (lines, decorators excluded)."""

LONG_FUNCTIONS = {
    "fwemu_drake.numerics.taylor_tape.expression": "one dispatch over the recorded operations' kinds",
}
"""The functions allowed beyond :data:`MAX_FUNCTION_LINES`, each with its reason. A ``TemplateSystem``'s
definition (``@TemplateSystem.define``), whose class body is one function by Drake's pattern, is allowed
as well."""


def _template_system(node: ast.FunctionDef) -> bool:
    return any("TemplateSystem" in ast.unparse(decorator) for decorator in node.decorator_list)


def _long_functions() -> dict[str, int]:
    """Every function (or method) over the limit that is not a TemplateSystem's definition: name → lines."""
    found = {}
    for module, path in MODULES.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and not _template_system(node):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_FUNCTION_LINES:
                    found[f"{module}.{node.name}"] = lines
    return found


def test_no_function_is_longer_than_80_lines_but_the_listed_exceptions():
    """The rule holds, and every exception is still needed (a function that got short leaves the list)."""
    long = _long_functions()
    assert set(long) - set(LONG_FUNCTIONS) == set(), long
    assert set(LONG_FUNCTIONS) - set(long) == set(), "exceptions no longer needed"


BUILDERS = ("fwemu_drake.run.diagram.build_emulation_diagram", "fwemu_drake.run.fast.diagram.build_fast_diagram")
"""The Diagram builders, loops over the stages (:data:`fwemu_drake.run.stages.STAGES`)."""


def _function(qualified: str) -> ast.FunctionDef:
    module, name = qualified.rsplit(".", 1)
    return next(node for node in ast.walk(ast.parse(MODULES[module].read_text()))
                if isinstance(node, ast.FunctionDef) and node.name == name)


def test_the_builders_are_short_loops_over_the_stages():
    for qualified in BUILDERS:
        node = _function(qualified)
        assert node.end_lineno - node.lineno + 1 < 60, qualified
        assert "add_stages" in ast.unparse(node), qualified


def _backend_names() -> set[str]:
    """The backends' names as the registry spells them (``name = "…"`` in the backend classes)."""
    names = set()
    for module in ("fwemu_drake.run.python_mode", "fwemu_drake.run.fast.mode"):
        for node in ast.walk(ast.parse(MODULES[module].read_text())):
            if (isinstance(node, ast.Assign) and [ast.unparse(t) for t in node.targets] == ["name"]
                    and isinstance(node.value, ast.Constant)):
                names.add(node.value.value)
    return names


def test_the_scenario_layer_never_branches_on_a_backend():
    """No comparison in ``scenario/`` reads a backend's name: what a backend can run is its own
    ``supports`` (the schema's default ``simulation_mode`` is a value, not a branch)."""
    names = _backend_names()
    assert names == {"python", "fast"}
    for module, path in MODULES.items():
        if not module.startswith("fwemu_drake.scenario"):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Compare):
                constants = {n.value for n in ast.walk(node) if isinstance(n, ast.Constant)}
                assert not constants & names, f"{module}:{node.lineno} compares with a backend's name"
