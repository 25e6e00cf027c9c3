"""Colour words -> the scene object a person means, hue first.

The names come from matplotlib's XKCD survey table (949 names) and the CSS4
table (148). A named colour is grounded on the objects' actual RGB values in
Oklab, a perceptual colour space, by hue: "navy", "cobalt" and "sky blue" keep
the hue of blue however dark or light they are, where a nearest neighbour on
all of CIELAB sends dark shades to the darkest object. The hue is first named
with a basic colour term, by a vote among the XKCD colours whose names end in
one ("forest green", "brick red", ...), so a colour between two
objects goes where people put it; if that term is not one of the objects
(a gold when there is no yellow block), the object nearest in hue wins.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

# Berlin and Kay's chromatic basic colour terms that are hues (the votes' labels); pink and
# brown are left out: they are light red and dark orange, i.e. lightness, not hue
BASIC_TERMS = ("red", "green", "blue", "yellow", "orange", "purple")
MIN_CHROMA = 0.04  # Oklab chroma below which a colour has no usable hue (greys, black, white)


def srgb_to_oklab(rgb: np.ndarray) -> np.ndarray:
    """sRGB in [0, 1] (..., 3) -> Oklab (..., 3): L, a, b."""
    c = np.asarray(rgb, dtype=np.float64)
    lin = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    lms = lin @ np.array([[0.4122214708, 0.5363325363, 0.0514459929],
                          [0.2119034982, 0.6806995451, 0.1073969566],
                          [0.0883024619, 0.2817188376, 0.6299787005]]).T
    return np.cbrt(lms) @ np.array([[0.2104542553, 0.7936177850, -0.0040720468],
                                    [1.9779984951, -2.4285922050, 0.4505937099],
                                    [0.0259040371, 0.7827717662, -0.8086757660]]).T


def hue_and_chroma(rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """sRGB (..., 3) -> Oklab hue in degrees [0, 360) and chroma."""
    lab = srgb_to_oklab(rgb)
    return np.degrees(np.arctan2(lab[..., 2], lab[..., 1])) % 360.0, np.hypot(lab[..., 1], lab[..., 2])


def hue_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = np.abs(np.asarray(a) - np.asarray(b)) % 360.0
    return np.minimum(d, 360.0 - d)


@lru_cache(maxsize=1)
def colour_table() -> dict[str, tuple[float, float, float]]:
    """Colour name (lower case, single spaces) -> sRGB in [0, 1]; XKCD names win over CSS4."""
    from matplotlib import colors

    table = {}
    for name, value in colors.CSS4_COLORS.items():
        table[name.lower()] = colors.to_rgb(value)
    for name, value in colors.XKCD_COLORS.items():
        table[_normalise(name.removeprefix("xkcd:"))] = colors.to_rgb(value)
    return table


def _normalise(text: str) -> str:
    return " ".join(re.sub(r"[^a-z0-9 ]+", " ", text.lower()).split())


@lru_cache(maxsize=1)
def _labelled_hues() -> tuple[np.ndarray, tuple[str, ...]]:
    """Hues of the XKCD colours whose name ends in a basic term, and that term."""
    from matplotlib import colors

    hues, labels = [], []
    for name, value in colors.XKCD_COLORS.items():
        words = _normalise(name.removeprefix("xkcd:")).split()
        if words and words[-1] in BASIC_TERMS:
            hue, chroma = hue_and_chroma(np.array(colors.to_rgb(value)))
            if chroma > MIN_CHROMA:
                hues.append(float(hue))
                labels.append(words[-1])
    return np.array(hues), tuple(labels)


def basic_term(rgb: tuple[float, float, float], k: int = 9) -> str | None:
    """The basic colour term people use for this colour's hue (None for greys)."""
    hue, chroma = hue_and_chroma(np.array(rgb))
    if chroma < MIN_CHROMA:
        return None
    hues, labels = _labelled_hues()
    d = hue_distance(hues, hue)
    votes: dict[str, float] = {}
    for i in np.argsort(d)[:k]:
        votes[labels[i]] = votes.get(labels[i], 0.0) + 1.0 / (d[i] + 2.0)
    return max(votes, key=votes.get)


@dataclass(frozen=True)
class ColourMention:
    phrase: str  # the colour name found in the text
    rgb: tuple[float, float, float]


def find_colour(text: str, max_words: int = 3) -> ColourMention | None:
    """The longest colour name in `text` (earliest if tied), e.g. "navy blue" in
    "walk to the navy blue block"."""
    words = _normalise(text).split()
    table = colour_table()
    for n in range(max_words, 0, -1):
        for i in range(len(words) - n + 1):
            phrase = " ".join(words[i : i + n])
            if phrase in table and phrase not in _NOT_COLOURS:
                return ColourMention(phrase, table[phrase])
    return None


# colour-table entries that are ordinary words in commands
_NOT_COLOURS = frozenset({"light", "dark", "deep", "pale", "bright", "dull", "lightish", "warm", "cool", "fresh",
                          "spring", "electric", "ugly", "bland", "shadow", "stone", "steel", "iron", "dust", "dirt",
                          "earth", "mud", "ice", "cloudy", "camo", "night", "medium", "off"})


def ground_colour(rgb: tuple[float, float, float], objects: dict[str, tuple[float, float, float]]
                  ) -> dict[str, float]:
    """Scores in [0, 1] of each object (name -> its sRGB) for a colour: 1 for the object the
    colour's basic term names, else by closeness in hue (greys: by Oklab distance)."""
    names = list(objects)
    obj = np.array([objects[n] for n in names])
    hue, chroma = hue_and_chroma(np.array(rgb))
    if chroma < MIN_CHROMA:
        d = np.linalg.norm(srgb_to_oklab(obj) - srgb_to_oklab(np.array(rgb)), axis=-1)
        return {n: float(np.exp(-4.0 * x)) for n, x in zip(names, d)}
    obj_hue, obj_chroma = hue_and_chroma(obj)
    # a grey object has no hue to match: it scores by plain Oklab distance, well below a hue match
    lab_d = np.linalg.norm(srgb_to_oklab(obj) - srgb_to_oklab(np.array(rgb)), axis=-1)
    scores = {n: float(np.exp(-hue_distance(h, hue) / 40.0) if c >= MIN_CHROMA else 0.5 * np.exp(-4.0 * d))
              for n, h, c, d in zip(names, obj_hue, obj_chroma, lab_d)}
    term = basic_term(rgb)
    for n in names:
        if term is not None and basic_term(objects[n]) == term:
            scores[n] = 1.0
    return scores
