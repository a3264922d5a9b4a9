"""One statement of one of MJX's JAX functions rewritten, and the function swapped in its module:
the mechanism of ``common.mjx_convex_fix``, ``common.mjx_clamped_actuators`` and
``common.mjx_manifold_points``.

The upstream source is read with ``inspect``, the statement (which must occur exactly once) is
replaced, the result compiled at the function's own line in MJX's file (tracebacks point at MJX's
lines) and run in the module's own namespace, so its globals resolve live as the original's do (a
function another amendment swaps in the module later is the one it calls), and it takes the place
of the module's function, so every
MJX function that calls it through the module runs the rewritten one from its next trace on
(compiled functions keep the code they were traced with). The rewritten function is marked
(``PATCHED_BY``): a second patch of the same function is refused rather than silently rebuilt
from MJX's file without the first. Another mujoco-mjx whose source lacks the statement makes
``install`` raise, naming the patch.
"""
from __future__ import annotations

import contextlib
import importlib
import inspect
import os
import textwrap
from dataclasses import dataclass, field

from .errors import SrMjxError

PATCHED_BY = "__sr_mjx_patched_by__"  # attribute naming the patch on a rewritten function


@dataclass
class SourcePatch:
    """``target`` (a statement of ``module.function``'s source, exactly, with its indentation)
    replaced by ``replacement``; ``env`` set to "upstream" before ``sr_mjx.common.mjx`` is
    imported keeps MJX's code; ``owner`` names the patch in messages."""

    module: str
    function: str
    target: str
    replacement: str
    env: str
    owner: str
    _functions: dict = field(default_factory=dict, repr=False)  # "upstream" and "fixed", set by install

    def wanted(self) -> bool:
        """False when the environment variable asks for MJX's own code ("upstream")."""
        value = os.environ.get(self.env, "").strip().lower() or "fixed"
        if value not in ("fixed", "upstream"):
            raise SrMjxError(f"{self.env} must be 'fixed' or 'upstream', got {value!r}")
        return value == "fixed"

    def installed(self) -> bool:
        """Whether this process's MJX runs the rewritten function."""
        return bool(self._functions)

    def install(self) -> None:
        """Rewrite and swap the function (idempotent). Call before the first jit trace of an MJX
        step; install before anything that replaces the same function with its own."""
        if self.installed():
            return
        mod = importlib.import_module(self.module)
        current = getattr(mod, self.function)
        if getattr(current, PATCHED_BY, None):
            raise SrMjxError(f"{self.module}.{self.function} was already rewritten by {getattr(current, PATCHED_BY)}; "
                             f"{self.owner} would drop that")
        if not inspect.isfunction(current) or current.__module__ != self.module:
            raise SrMjxError(f"{self.module}.{self.function} is no longer MJX's function (something replaced it first); "
                             f"install {self.owner} before it")
        lines, first_line = inspect.getsourcelines(current)
        source = textwrap.dedent("".join(lines))
        if source.count(self.target) != 1:
            raise SrMjxError(f"mujoco-mjx's {self.module.rsplit('.', 1)[-1]}.{self.function} no longer has the statement "
                             f"{self.target.strip()!r} that {self.owner} amends; check whether this mujoco-mjx version "
                             f"still needs the fix, or set {self.env}=upstream")
        code = "\n" * (first_line - 1) + source.replace(self.target, self.replacement)  # at the function's line in MJX's file
        compiled = compile(code, mod.__file__, "exec")
        # in the module's own namespace (which also puts it in the function's place): the rewritten
        # function looks its globals up live, as MJX's does, so a function another amendment swaps
        # in the module later is the one it calls
        exec(compiled, vars(mod))  # noqa: S102
        fixed = getattr(mod, self.function)
        setattr(fixed, PATCHED_BY, self.owner)
        self._functions.update(upstream=current, fixed=fixed)

    @contextlib.contextmanager
    def upstream_code(self):
        """Within the block, MJX's own function (for A/B measurements), whatever was in place
        before restored after it; only functions first traced inside the block use it."""
        if not self.installed():
            yield
            return
        mod = importlib.import_module(self.module)
        previous = getattr(mod, self.function)  # the rewritten function, or another module's over it
        setattr(mod, self.function, self._functions["upstream"])
        try:
            yield
        finally:
            setattr(mod, self.function, previous)
