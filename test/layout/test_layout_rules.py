"""The layout's rules, read from the source's imports (every import, also inside functions and
under TYPE_CHECKING): the subpackages by concept depend one way, no module imports itself round
a circle, nothing outside ``sim`` uses the simulation but the nodes and the adapter that run
it (node shells only), no node imports another, and the bridge uses nothing of tams_pour.

``TAMS_POUR_SRC`` points the rules at another tree's ``src`` (how they were shown to fail on
the flat ``core`` of a8fa806)."""
import ast
import collections
import os

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.environ.get('TAMS_POUR_SRC', os.path.join(HERE, '..', '..', 'src'))
PACKAGE = os.path.join(SRC, 'tams_pour')

#: the ROS-free subpackages; each may import only those before it (and the leaves)
ORDER = ('geometry', 'cell', 'motion', 'arm', 'planning', 'liquid', 'control', 'lab', 'sim')
LEAVES = ('errors', 'files')
#: outside sim, what may use it: the node shells that run the simulation
RUN_THE_SIMULATION = {
    'tams_pour.nodes.sim_arm', 'tams_pour.nodes.sim_gripper', 'tams_pour.nodes.sim_liquid',
    'tams_pour.nodes.sim_camera', 'tams_pour.nodes.simulate_lab', 'tams_pour.nodes.demo',
    'tams_pour.nodes.pour_amount_batch'}      # --draw-plant: the simulated cell's plant


def modules() -> dict[str, str]:
    """Dotted name -> file of every module of the package."""
    found = {}
    for folder, _, names in os.walk(PACKAGE):
        for name in names:
            if name.endswith('.py'):
                path = os.path.join(folder, name)
                dotted = os.path.relpath(path, SRC)[:-3].replace(os.sep, '.')
                found[dotted.removesuffix('.__init__')] = path
    return found


def imports_of(name: str, path: str, known) -> set[str]:
    """The tams_pour modules ``name`` (at ``path``) imports, resolved to known modules."""
    package = name if path.endswith('__init__.py') else name.rsplit('.', 1)[0]
    targets = set()
    for node in ast.walk(ast.parse(open(path).read(), path)):
        if isinstance(node, ast.Import):
            targets.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split('.')[:len(package.split('.')) - node.level + 1]
                module = '.'.join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ''
            submodules = {f'{module}.{alias.name}' for alias in node.names} & set(known)
            targets.update(submodules)
            if len(submodules) < len(node.names):    # names of the module itself
                targets.add(module)
    resolved = set()
    for target in targets:
        while target not in known and '.' in target:
            target = target.rsplit('.', 1)[0]
        if target in known and target != name and target.startswith('tams_pour.'):
            resolved.add(target)
    return resolved


@pytest.fixture(scope='module')
def graph() -> dict[str, set[str]]:
    known = modules()
    return {name: imports_of(name, path, known) for name, path in known.items()}


def part(module: str) -> str:
    """The subpackage (or top-level module) ``tams_pour.X...`` belongs to: X."""
    return module.split('.')[1] if module.count('.') >= 1 else ''


def test_the_subpackages_by_concept_exist():
    missing = [p for p in ORDER + ('ros', 'bridge', 'nodes')
               if not os.path.isfile(os.path.join(PACKAGE, p, '__init__.py'))]
    assert not missing, f'no subpackage {missing} under {PACKAGE}'


def test_the_ros_free_subpackages_depend_one_way(graph):
    wrong = []
    for module, targets in graph.items():
        here = part(module)
        if here not in ORDER:
            continue
        allowed = set(ORDER[:ORDER.index(here) + 1]) | set(LEAVES)
        wrong += [f'{module} imports {t}' for t in sorted(targets) if part(t) not in allowed]
    assert not wrong, '\n'.join(wrong)


def test_the_leaves_import_nothing_of_the_package(graph):
    wrong = [f'{m} imports {t}' for m in graph if part(m) in LEAVES and m.count('.') == 1
             for t in graph[m]]
    assert not wrong, '\n'.join(wrong)


def test_nothing_outside_sim_uses_the_simulation_but_what_runs_it(graph):
    wrong = [f'{m} imports {t}' for m, targets in sorted(graph.items())
             if part(m) != 'sim' and m not in RUN_THE_SIMULATION
             for t in sorted(targets) if part(t) == 'sim']
    assert not wrong, '\n'.join(wrong)


def test_the_bridge_uses_nothing_of_tams_pour(graph):
    wrong = [f'{m} imports {t}' for m, targets in graph.items() if part(m) == 'bridge'
             for t in targets if part(t) != 'bridge']
    assert not wrong, '\n'.join(wrong)


def test_no_node_imports_another_node(graph):
    wrong = [f'{m} imports {t}' for m, targets in graph.items() if part(m) == 'nodes'
             for t in targets if part(t) == 'nodes' and t != 'tams_pour.nodes']
    assert not wrong, '\n'.join(wrong)


def test_no_module_imports_itself_round_a_circle(graph):
    circles = []
    state: dict[str, int] = collections.defaultdict(int)      # 0 new, 1 on the path, 2 done
    path: list[str] = []

    def visit(module):
        state[module] = 1
        path.append(module)
        for target in sorted(graph.get(module, ())):
            if state[target] == 1:
                circles.append(' -> '.join(path[path.index(target):] + [target]))
            elif state[target] == 0:
                visit(target)
        path.pop()
        state[module] = 2

    for module in sorted(graph):
        if state[module] == 0:
            visit(module)
    assert not circles, '\n'.join(circles)


@pytest.mark.parametrize('subpackage', ORDER)
def test_each_subpackage_has_a_one_line_docstring_and_a_small_facade(subpackage):
    """pytransform3d's way: the ``__init__`` opens with one line and re-exports a small API
    from its own modules, every name of ``__all__`` imported there (and nothing else)."""
    path = os.path.join(PACKAGE, subpackage, '__init__.py')
    tree = ast.parse(open(path).read(), path)
    doc = ast.get_docstring(tree) or ''
    assert doc and len(doc.splitlines()[0]) <= 100 and doc.splitlines()[0].endswith('.'), doc
    imported, listed = [], None
    for node in tree.body:
        if isinstance(node, ast.ImportFrom):
            assert node.level == 1 and node.module, f'{path}: imports {node.module} from outside'
            imported += [alias.asname or alias.name for alias in node.names]
        elif isinstance(node, ast.Assign) and getattr(node.targets[0], 'id', '') == '__all__':
            listed = ast.literal_eval(node.value)
    assert listed is not None, f'{path}: no __all__'
    assert sorted(listed) == sorted(imported), (set(listed) ^ set(imported))
    assert 0 < len(listed) <= 30, f'{path}: {len(listed)} names is no small facade'


def test_no_source_file_over_500_lines_and_no_function_over_80():
    """Small modules, small functions: what a newcomer can read in one go."""
    long = []
    for path in sorted(modules().values()):
        text = open(path).read()
        if text.count('\n') > 500:
            long.append(f'{path}: {text.count(chr(10))} lines')
        for node in ast.walk(ast.parse(text, path)):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                length = node.end_lineno - node.lineno + 1
                if length > 80:
                    long.append(f'{path}:{node.lineno} {node.name}: {length} lines')
    assert not long, '\n'.join(long)


def test_only_the_cell_reads_the_raw_yaml():
    """The cell's YAML is read once into typed records; ``cell.raw`` is for cell/ alone (the
    lab's ``setup.raw`` is the lab's own)."""
    wrong = []
    for name, path in sorted(modules().items()):
        if part(name) == 'cell':
            continue
        for node in ast.walk(ast.parse(open(path).read(), path)):
            if isinstance(node, ast.Attribute) and node.attr == 'raw':
                base = node.value
                owner = base.attr if isinstance(base, ast.Attribute) else getattr(base, 'id', '')
                if 'cell' in owner:
                    wrong.append(f'{path}:{node.lineno}')
    assert not wrong, '\n'.join(wrong)
