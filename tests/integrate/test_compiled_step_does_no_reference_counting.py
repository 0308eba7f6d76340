"""The coupled step's compiled functions are built without numba's reference counting (``_nrt=False``).

Why it matters (tbcstudy.core.integrate.coupled, "No reference counting"): with the runtime on, every call of a
helper increfs and decrefs each array of its NamedTuple arguments, which made a per-wheel lookup cost 30 times
its work. A helper added without the flag would silently bring that back; these tests fail instead."""

from __future__ import annotations

import numba.core.registry
import pytest

from tbcstudy.core.integrate import coupled, kernels, loop, stops
from tbcstudy.core.structure import moving_load

# compiled functions that take their flag from the caller: the loop runs without the runtime under coupled_chunk
# and moving_load_chunk, and with it under a caller's own force function (which may allocate)
INHERIT = {"kernels.run_chunk", "kernels._newmark_step", "kernels._zhai_step"}


def _dispatchers(module):
    for name, obj in vars(module).items():
        if isinstance(obj, numba.core.registry.CPUDispatcher) and obj.py_func.__module__ == module.__name__:
            yield f"{module.__name__.rsplit('.', 1)[-1]}.{name}", obj


@pytest.mark.parametrize("module", [coupled, kernels, loop, stops, moving_load], ids=lambda m: m.__name__)
def test_every_compiled_step_function_is_declared_without_the_runtime(module):
    found = dict(_dispatchers(module))
    assert found, f"no compiled functions found in {module.__name__}"
    with_runtime = sorted(k for k, d in found.items() if k not in INHERIT and d.targetoptions.get("_nrt") is not False)
    assert with_runtime == [], f"declare these with _nrt=False (or list them in INHERIT, why): {with_runtime}"
    inheriting = sorted(k for k in found if k in INHERIT)
    assert all("_nrt" not in found[k].targetoptions for k in inheriting)   # they must take the caller's flag



def test_the_detailed_contact_model_is_called_without_the_runtime():
    # it allocates nothing (its work rows are in its Params), so it registers with runtime=False and the step's
    # call of it carries no reference counting either (interface.contact_forces picks the overload by that)
    from tbcstudy.core.contact import interface, kernel

    assert interface._IMPLEMENTATIONS[kernel.Params] == (kernel.evaluate, False)
    for fn in (kernel.evaluate, kernel.evaluate_contact_into):
        assert fn.targetoptions.get("_nrt") is False, fn.py_func.__name__
