"""The package itself: the stubs match the extension, the extension links
no libtorch, and blimpsim imports beside PyTorch."""

import ast
import inspect
import subprocess
from pathlib import Path

import blimpsim
from blimpsim import _core
from conftest import run_python


def stub_tree():
    path = Path(blimpsim.__file__).with_name("_core.pyi")
    return ast.parse(path.read_text())


def test_stubs_name_exactly_the_extensions_public_api():
    tree = stub_tree()
    stubbed = {}
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            stubbed[node.name] = node
        elif isinstance(node, ast.ClassDef):
            stubbed[node.name] = node
        elif isinstance(node, ast.AnnAssign):
            stubbed[node.target.id] = node
    public = {n for n in dir(_core) if not n.startswith("_")} | {"__version__"}
    assert set(stubbed) == public
    for name, node in stubbed.items():
        if isinstance(node, ast.FunctionDef):
            sig = inspect.signature(getattr(_core, name))
            assert [a.arg for a in node.args.args] == list(sig.parameters), name
        if isinstance(node, ast.ClassDef) and not issubclass(getattr(_core, name), BaseException):
            cls = getattr(_core, name)
            methods = {m.name: m for m in node.body if isinstance(m, ast.FunctionDef)}
            real = {n for n in dir(cls) if not n.startswith("_")}
            assert set(methods) - {"__init__"} == real, name
            for m, fn in methods.items():
                if m == "__init__" or any(getattr(d, "id", None) == "property" for d in fn.decorator_list):
                    assert m == "__init__" or inspect.isdatadescriptor(inspect.getattr_static(cls, m)), f"{name}.{m}"
                    continue
                params = list(inspect.signature(getattr(cls, m)).parameters)
                assert [a.arg for a in fn.args.args] == params, f"{name}.{m}"


def test_exception_tree():
    assert issubclass(blimpsim.ConfigError, blimpsim.BlimpError) and issubclass(blimpsim.ConfigError, ValueError)
    assert issubclass(blimpsim.ActionError, ValueError)
    assert issubclass(blimpsim.NeedsResetError, RuntimeError)
    assert issubclass(blimpsim.SimulationError, blimpsim.BlimpError)


def test_the_extension_links_no_libtorch():
    out = subprocess.run(["ldd", _core.__file__], capture_output=True, text=True, check=True).stdout
    assert "libmujoco" in out, out
    assert "libtorch" not in out and "libc10" not in out, out


def test_models_are_package_data():
    for plant, name in (("physical", "blimp.xml"), ("gazebo", "blimp-gazebo.xml")):
        path = Path(blimpsim.model_path(plant))
        assert path.is_file() and path.name == name
        assert Path(blimpsim.__file__).parent in path.parents


def test_blimpsim_and_torch_in_one_process():
    out = run_python(
        "import torch, blimpsim, gymnasium as gym, numpy as np\n"
        "env = gym.make('blimpsim/BlimpCoil-v0')\n"
        "obs, _ = env.reset(seed=0)\n"
        "x = torch.as_tensor(obs)\n"
        "net = torch.nn.Linear(8, 4)\n"
        "obs, *_ = env.step(net(x).detach().numpy())\n"
        "import sys; libs = open('/proc/self/maps').read()\n"
        "print('ok', torch.__version__, libs.count('libtorch_cpu.so') > 0)\n"
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("ok")
