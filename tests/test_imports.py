"""The project's import graph: the rooms import in order (guidance < envs < agents.control < agents.runs < train), no cycle,
no module imports train.py (the CLI), and every import of the project's own modules goes through ``attitude_gym`` (issue 20:
the bare names are PyPI packages too)."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("guidance", "envs", "agents")
OLD_NAMES = {*PACKAGES, "train"}  # the top-level names the distribution installed before attitude_gym
TRAIN = "attitude_gym.train"


def _module(path: Path) -> str:
    """``envs/core.py`` -> ``attitude_gym.envs.core`` (attitude_gym/envs links to envs/)."""
    parts = ["attitude_gym", *path.relative_to(ROOT).with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _typing_only(tree: ast.AST) -> set[int]:
    """The ids of the import nodes under ``if TYPE_CHECKING:`` (annotations only: no import at run time, so no cycle)."""
    out: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            out |= {id(n) for stmt in node.body for n in ast.walk(stmt) if isinstance(n, ast.Import | ast.ImportFrom)}
    return out


def _imports(path: Path, package: str = "") -> list[str]:
    """The absolute names ``path`` imports at run time anywhere in its body (``from pkg import name`` gives ``pkg.name``)."""
    out: list[str] = []
    tree = ast.parse(path.read_text(), str(path))
    typing_only = _typing_only(tree)
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join([*package.split(".")[: len(package.split(".")) - node.level + 1], *([base] if base else [])])
            out += [f"{base}.{a.name}" for a in node.names]
    return out


def _graph() -> dict[str, set[str]]:
    """Module -> the project modules it imports anywhere in its body (function-level imports included, ``TYPE_CHECKING`` ones not)."""
    files = {_module(p): p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in files.items():
        deps: set[str] = set()
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for t in _imports(path, package):
            if t == TRAIN:
                deps.add(TRAIN)
            while t and t not in files:  # a name imported from a module: the module itself
                t = t.rpartition(".")[0]
            if t and t != name:
                deps.add(t)
        graph[name] = deps
    return graph


def test_no_module_of_the_project_imports_train_py() -> None:
    assert not [m for m, deps in _graph().items() if TRAIN in deps]


def test_the_import_graph_has_no_cycle() -> None:
    graph = _graph()
    state: dict[str, int] = {}  # 1: on the stack, 2: done
    cycles: list[list[str]] = []

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        for dep in sorted(graph.get(node, ())):
            if state.get(dep) == 1:
                cycles.append([*stack[stack.index(dep) :], dep])
            elif dep not in state and dep in graph:
                visit(dep, [*stack, dep])
        state[node] = 2

    for module in sorted(graph):
        if module not in state:
            visit(module, [module])
    assert not cycles, f"import cycles: {cycles}"


def test_the_graph_sees_the_imports() -> None:  # the checks above would pass on an empty graph
    graph = _graph()
    assert "attitude_gym.agents.runs.backend" in graph["attitude_gym.agents.runs.report"]
    assert "attitude_gym.agents.runs.baselines" in graph["attitude_gym.agents.runs.rllib"]
    assert "attitude_gym.agents.runs.rllib" not in graph["attitude_gym.agents.runs.report"]
    assert "attitude_gym.guidance.kinematics" in graph["attitude_gym.envs.core"]


def test_nothing_imports_the_bare_top_level_names() -> None:
    """An import of the bare ``envs``, ``agents``, ``guidance`` or ``train`` anywhere would load a module a second time under
    another name (class identity breaks), or PyPI's package of that name where one is installed."""
    files = [p for p in ROOT.rglob("*.py") if not ({".venv", ".venv-rllib", "build", "attitude_gym"} & set(p.relative_to(ROOT).parts))]
    assert len(files) > 50 and ROOT / "train.py" in files
    bare = sorted(f"{p.relative_to(ROOT)}: {t}" for p in files for t in _imports(p) if t.split(".")[0] in OLD_NAMES)
    assert not bare, bare


#: the rooms in import order: a module may import its own room and the rooms before it, never one after it
ROOMS = ("attitude_gym.guidance", "attitude_gym.envs", "attitude_gym.agents.control", "attitude_gym.agents.runs", TRAIN)
#: modules of agents/ outside both agent rooms, shared by them (the rollout and metrics, number checks, the re-exports):
#: they rank with agents.control
SHARED_AGENTS = "attitude_gym.agents"


def _room(module: str) -> int:
    """The index in :data:`ROOMS` of the room ``module`` lives in (``attitude_gym.agents.evaluation``: agents.control's)."""
    for i, room in reversed(list(enumerate(ROOMS))):
        if module == room or module.startswith(room + "."):
            return i
    if module == SHARED_AGENTS or module.startswith(SHARED_AGENTS + "."):
        return ROOMS.index("attitude_gym.agents.control")
    raise ValueError(f"{module} is in no room")


def room_order_violations(graph: dict[str, set[str]]) -> list[str]:
    """``a -> b`` for every import of a module ``b`` of a later room than ``a``'s."""
    return sorted(f"{a} -> {b}" for a, deps in graph.items() for b in deps if _room(b) > _room(a))


def test_the_rooms_import_in_order() -> None:
    """guidance < envs < agents.control < agents.runs < train: no room imports a later one."""
    assert not room_order_violations(_graph())


def test_the_room_order_check_can_fail() -> None:
    graph = _graph()
    bad = {**graph, "attitude_gym.guidance.kinematics": {*graph["attitude_gym.guidance.kinematics"], "attitude_gym.envs.core"}}
    assert room_order_violations(bad) == ["attitude_gym.guidance.kinematics -> attitude_gym.envs.core"]
    bad = {**graph, "attitude_gym.envs.core": {*graph["attitude_gym.envs.core"], "attitude_gym.agents.evaluation"}}
    assert room_order_violations(bad) == ["attitude_gym.envs.core -> attitude_gym.agents.evaluation"]
    bad = {**graph, "attitude_gym.agents.control.residual": {"attitude_gym.agents.runs.config"}}
    assert room_order_violations(bad) == ["attitude_gym.agents.control.residual -> attitude_gym.agents.runs.config"]
    assert room_order_violations({"attitude_gym.agents.runs.run": {TRAIN}}) == [f"attitude_gym.agents.runs.run -> {TRAIN}"]
    assert _room("attitude_gym.agents.evaluation") == _room("attitude_gym.agents.control.tuning") < _room("attitude_gym.agents.runs")
