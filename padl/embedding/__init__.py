"""Stage 1 of PADL: a shared skill space for motions and language."""

from padl.embedding.model import slerp

__all__ = ["slerp"]
