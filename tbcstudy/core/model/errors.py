"""The one error of bad scenario input (a leaf module: the model parts, the excitations and the scenario file
reader all raise it, and none of them may import another to get it)."""

from __future__ import annotations

from typing import Any

__all__ = ["ScenarioError"]


class ScenarioError(ValueError):
    """Bad scenario input: names the file, the key path, the value and what is allowed."""

    def __init__(self, source: str, key: str, value: Any, allowed: str):
        self.source, self.key, self.value, self.allowed = source, key, value, allowed
        super().__init__(f"{source}: {key} = {value!r}: {allowed}")
