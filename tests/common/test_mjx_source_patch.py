"""``common.mjx_source_patch.SourcePatch`` on a small module written for the test (not MJX): the
statement rewritten and the function swapped, MJX's code back inside ``upstream_code``, and clear
errors for a source without the statement and for a function something else replaced first."""
import sys

import pytest

from sr_mjx.common.errors import SrMjxError
from sr_mjx.common.mjx_source_patch import SourcePatch

SOURCE = '''
def scale(x):
    y = 2 * x
    return y


def caller(x):
    return scale(x) + 1
'''


@pytest.fixture
def toy(tmp_path, monkeypatch):
    name = f"sr_mjx_toy_{abs(hash(str(tmp_path)))}"
    (tmp_path / f"{name}.py").write_text(SOURCE)
    monkeypatch.syspath_prepend(str(tmp_path))
    import importlib

    yield importlib.import_module(name)
    sys.modules.pop(name, None)


def _patch(module: str, target: str = "    y = 2 * x\n") -> SourcePatch:
    return SourcePatch(module=module, function="scale", target=target, replacement="    y = 3 * x\n", env="SR_MJX_TOY", owner="the toy patch")


def test_the_rewritten_function_runs_through_the_module_and_upstream_code_brings_the_original_back(toy):
    patch = _patch(toy.__name__)
    assert not patch.installed() and toy.caller(1) == 3
    patch.install()
    assert patch.installed() and toy.caller(1) == 4
    with patch.upstream_code():
        assert toy.caller(1) == 3
    assert toy.caller(1) == 4


def test_a_source_without_the_statement_is_refused_naming_the_patch(toy):
    with pytest.raises(SrMjxError, match="the toy patch"):
        _patch(toy.__name__, target="    y = 5 * x\n").install()


def test_a_function_replaced_by_another_module_first_is_refused(toy):
    toy.scale = lambda x: x
    with pytest.raises(SrMjxError, match="no longer MJX's function"):
        _patch(toy.__name__).install()


def test_a_second_patch_of_a_rewritten_function_is_refused_naming_the_first(toy):
    _patch(toy.__name__).install()
    second = SourcePatch(module=toy.__name__, function="scale", target="    return y\n", replacement="    return y + 1\n",
                         env="SR_MJX_TOY2", owner="a second patch")
    with pytest.raises(SrMjxError, match="already rewritten by the toy patch"):
        second.install()
    assert toy.caller(1) == 4  # the first patch stands


def test_the_rewritten_function_calls_what_its_module_holds_now(toy):
    """Its globals are the module's own: a function swapped in the module after the patch (as
    ``common.mjx_sat_matmul`` swaps ``_sat_gaussmap`` under the patched ``_convex_convex``) is
    the one it calls."""
    patch = SourcePatch(module=toy.__name__, function="caller", target="    return scale(x) + 1\n",
                        replacement="    return scale(x) + 2\n", env="SR_MJX_TOY", owner="the toy patch")
    patch.install()
    assert toy.caller(1) == 4
    toy.scale = lambda x: 10 * x
    assert toy.caller(1) == 12
