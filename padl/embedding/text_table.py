"""The text encoder's outputs stored beside an embedding checkpoint (`texts.pt`).

A skill space needs its frozen text encoder (all-MiniLM-L6-v2 by default, a 90 MB package) for
every command it turns into a latent. A checkpoint folder can hold that encoder's outputs for
the texts it is commonly asked for (its dataset's captions and the standard skill commands):
`SkillSpace.load` then answers those from the table, and builds the encoder only for a text the
table lacks, so evaluation under the standard conditions runs where the encoder is not
installed (a machine without network, say). Each text is encoded alone, as a command is at run
time, so a stored row equals what the encoder gives that text on the machine that wrote it.
The table holds outputs, never encoder weights.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from pathlib import Path

import torch
from torch import Tensor

from padl.embedding.text_encoders import TextEncoder, make_text_encoder
from padl.errors import PadlError

TEXTS_FILE = "texts.pt"


def write_text_table(folder: Path, encoder: TextEncoder, texts: Iterable[str]) -> int:
    """Encode each distinct text alone and write `folder`/texts.pt (under a temporary name,
    then renamed). -> the number of texts stored."""
    unique = [t for t in dict.fromkeys(texts) if t.strip()]
    rows = torch.stack([encoder.encode_alone(t) for t in unique]) if unique else torch.zeros(0, encoder.dim)
    folder = Path(folder)
    tmp = folder / f".{TEXTS_FILE}.partial"
    try:
        torch.save({"encoder": encoder.name, "texts": unique, "embeddings": rows.float().contiguous()}, tmp)
        os.replace(tmp, folder / TEXTS_FILE)
    finally:
        if tmp.exists():
            tmp.unlink()
    return len(unique)


def read_text_table(folder: Path) -> tuple[str, dict[str, Tensor]] | None:
    """(encoder name, text -> embedding) of `folder`/texts.pt, or None where there is none."""
    path = Path(folder) / TEXTS_FILE
    if not path.is_file():
        return None
    try:
        saved = torch.load(path, weights_only=True, map_location="cpu")
        texts, rows = list(saved["texts"]), saved["embeddings"]
        if rows.ndim != 2 or rows.shape[0] != len(texts):
            raise ValueError(f"{len(texts)} texts but embeddings of shape {tuple(rows.shape)}")
        return str(saved["encoder"]), dict(zip(texts, rows.float()))
    except Exception as exc:
        raise PadlError(f"{path}: unreadable text table ({type(exc).__name__}: {exc})") from None


class StoredTextEncoder(TextEncoder):
    """A table's rows for the texts it holds; the real encoder (made on first need) for others."""

    def __init__(self, name: str, table: dict[str, Tensor], make: Callable[[], TextEncoder]):
        super().__init__(name)
        if not table:
            raise PadlError(f"text encoder {name!r}: the stored text table is empty")
        self._table = table
        self._make = make
        self._live: TextEncoder | None = None
        self.dim = int(next(iter(table.values())).numel())

    def _encode_batch(self, texts: list[str]) -> Tensor:
        missing = [t for t in texts if t not in self._table]
        live = dict(zip(missing, self._live_encoder(missing).encode(missing))) if missing else {}
        return torch.stack([self._table[t] if t in self._table else live[t] for t in texts])

    def _live_encoder(self, missing: list[str]) -> TextEncoder:
        if self._live is None:
            try:
                self._live = self._make()
            except PadlError as exc:
                raise PadlError(f"{missing[0]!r} is not among the {len(self._table)} texts stored with this skill "
                                f"space, and {exc}") from None
        return self._live


def stored_or_live_encoder(folder: Path, name: str) -> TextEncoder:
    """The encoder a skill space in `folder` made with encoder `name` uses: the folder's stored
    table when it has one from that encoder, else the encoder itself."""
    saved = read_text_table(folder)
    if saved is None or saved[0] != name:
        return make_text_encoder(name)
    return StoredTextEncoder(name, saved[1], lambda: make_text_encoder(name))
