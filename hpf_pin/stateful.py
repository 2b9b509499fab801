"""What observers and controllers share: their declared state, copied and restored."""

from __future__ import annotations

import copy

__all__ = ["Stateful"]


class Stateful:
    """An algorithm whose state between periods is declared, so it can be copied and restored.

    ``state_fields`` names the attributes the stability check linearises, each with its kind:
    ``"q"`` (a configuration, on the joint manifold) or ``"v"`` (a vector). ``robust_fields``
    and ``learning_fields`` name the robust gains and the learning rates the check sets to
    zero. ``_state_attrs`` names everything :meth:`state` copies.
    """

    state_fields: tuple[tuple[str, str], ...] = ()
    robust_fields: tuple[str, ...] = ()
    learning_fields: tuple[str, ...] = ()
    _state_attrs: tuple[str, ...] = ()

    def state(self) -> dict:
        """A copy of the whole state (estimates, weights, integrators, anything pending)."""
        return {a: copy.deepcopy(getattr(self, a)) for a in self._state_attrs}

    def restore(self, state: dict) -> None:
        """Return to a state from :meth:`state`."""
        for a, v in state.items():
            setattr(self, a, copy.deepcopy(v))
