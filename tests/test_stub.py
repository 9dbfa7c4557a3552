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
    nn functions taking its options must be those (docs/architecture.md); GradientWorker
    and ParameterServer take the options as keywords through the same table."""
    core = _core.trainer_defaults()
    for owner, function in [
        ("", "nn_rollout_loss_and_grad"),
        ("", "nn_adam_step"),
    ]:
        defaults = {k: v for k, v in _stub_defaults(owner, function).items() if k in core}
        assert defaults, (owner, function)
        assert defaults == {k: core[k] for k in defaults}, (owner, function)
    # The LSTM's size (the paper's 256) likewise, wherever a function takes it.
    for owner, function in [
        ("Policy", "__init__"),
        ("", "nn_init"),
        ("", "nn_param_specs"),
        ("", "save_policy_checkpoint"),
    ]:
        assert _stub_defaults(owner, function)["hidden"] == core["hidden"], (owner, function)


def test_workers_take_the_trainers_options_by_name():
    """GradientWorker and ParameterServer apply their keywords through the trainer's table:
    the defaults are the trainer's, and a name that is not one of their options is refused."""
    import deepig
    import pytest

    worker = _core.GradientWorker(deepig.make_config(rows=4, cols=4, obs_height=8, obs_width=8))
    assert worker.units == _core.trainer_defaults()["units_per_thread"]
    with pytest.raises(TypeError, match="unknown GradientWorker option 'lr'"):
        _core.GradientWorker(deepig.make_config(), lr=1e-3)
    with pytest.raises(TypeError, match="unknown ParameterServer option 'gamma'"):
        _core.ParameterServer(42, 42, gamma=0.9)
    with pytest.raises(TypeError, match="'tmax' must be an int"):
        _core.GradientWorker(deepig.make_config(), tmax=2.5)
