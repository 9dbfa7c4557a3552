"""_core.pyi names exactly what deepig._core exports (classes, members, functions)."""

import ast
import inspect
from pathlib import Path

from deepig import _core

STUB = Path(__file__).resolve().parents[1] / "python" / "deepig" / "_core.pyi"


def _stub_names():
    tree = ast.parse(STUB.read_text())
    top, members = set(), {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            top.add(node.name)
            names = set()
            for item in node.body:
                if isinstance(item, ast.FunctionDef):
                    names.add(item.name)
                elif isinstance(item, ast.AnnAssign):
                    names.add(item.target.id)
            members[node.name] = names
        elif isinstance(node, ast.FunctionDef):
            top.add(node.name)
        elif isinstance(node, ast.AnnAssign):
            top.add(node.target.id)
    return top, members


def _public(names):
    return {
        n for n in names if not n.startswith("_") or n in {"__init__", "__copy__", "__deepcopy__"}
    }


def test_stub_matches_module():
    top, members = _stub_names()
    module_top = {n for n in dir(_core) if not n.startswith("_")}
    assert top == module_top
    for cls_name, names in members.items():
        cls = getattr(_core, cls_name)
        own = set()
        for klass in inspect.getmro(cls):
            if klass.__module__.startswith("deepig"):
                own |= set(vars(klass))
        assert _public(names) == _public(own), cls_name


def _stub_defaults(owner: str, function: str) -> dict:
    """The keyword defaults the stub writes for ``owner.function`` (owner "" = module)."""
    tree = ast.parse(STUB.read_text())
    body = tree.body
    if owner:
        body = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == owner).body
    fn = next(n for n in body if isinstance(n, ast.FunctionDef) and n.name == function)
    args = fn.args
    named = args.args[len(args.args) - len(args.defaults) :] + args.kwonlyargs
    values = list(args.defaults) + list(args.kw_defaults)
    return {a.arg: ast.literal_eval(v) for a, v in zip(named, values) if v is not None}


def test_stub_defaults_are_the_cpp_trainer_defaults():
    """Table I is written once, in C++ (TrainerConfig): the stub's keyword defaults of the
    functions taking its options must be those (docs/architecture.md)."""
    core = _core.trainer_defaults()
    core = {**core, "units": core["units_per_thread"]}
    for owner, function in [
        ("GradientWorker", "__init__"),
        ("ParameterServer", "__init__"),
        ("", "nn_rollout_loss_and_grad"),
        ("", "nn_adam_step"),
    ]:
        defaults = {k: v for k, v in _stub_defaults(owner, function).items() if k in core}
        assert defaults, (owner, function)
        assert defaults == {k: core[k] for k in defaults}, (owner, function)
