"""A dict with a size bound, for caches fed by user text (a live session sees endless new commands)."""

from __future__ import annotations

from typing import TypeVar

K = TypeVar("K")
V = TypeVar("V")


class BoundedDict(dict[K, V]):
    """Insertion-ordered dict that drops its oldest entry when a new key would exceed `max_size`."""

    def __init__(self, max_size: int):
        super().__init__()
        if max_size < 1:
            raise ValueError("max_size must be at least 1")
        self.max_size = max_size

    def __setitem__(self, key: K, value: V) -> None:
        if key not in self and len(self) >= self.max_size:
            del self[next(iter(self))]
        super().__setitem__(key, value)
