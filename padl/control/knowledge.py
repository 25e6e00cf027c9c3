"""World knowledge for colour grounding: things whose colour people take for granted.

The colour tables name colours ("navy", "tomato", "eggplant"); a command may
instead name a thing ("the one like a stop sign"). This small lexicon gives such
things a colour name from the tables; the parser matches a command's words to
its keys with the sentence encoder, so paraphrases ("fire engine" for "fire
truck") find them too. It is general knowledge, written before and independently
of the evaluation commands.
"""

from __future__ import annotations

THING_COLOURS: dict[str, str] = {
    # red
    "stop sign": "red", "fire truck": "red", "fire hydrant": "red", "strawberry": "red", "cherry": "red",
    "blood": "red", "ketchup": "red", "rose": "red", "ladybug": "red", "brick": "brick red", "ruby": "ruby",
    "cardinal": "red", "lobster": "red", "chili pepper": "red", "apple": "red", "mars": "red",
    # orange
    "sunset": "orange", "carrot": "orange", "pumpkin": "pumpkin", "traffic cone": "orange", "basketball": "orange",
    "tangerine": "tangerine", "tiger": "orange", "autumn leaves": "burnt orange", "goldfish": "orange",
    "fox": "orange", "flame": "orange", "lava": "orange", "apricot": "apricot", "lion": "orange",
    # green
    "grass": "grass green", "frog": "green", "leaf": "leaf green", "forest": "forest green", "lime": "lime",
    "emerald": "emerald", "broccoli": "green", "cucumber": "green", "money": "green", "jade": "jade",
    "pine tree": "pine", "moss": "moss green", "shamrock": "shamrock", "avocado": "avocado", "cactus": "green",
    # blue
    "sky": "sky blue", "ocean": "ocean blue", "sea": "sea blue", "sapphire": "sapphire", "blueberry": "blueberry",
    "jeans": "denim blue", "denim": "denim blue", "police uniform": "navy blue", "swimming pool": "blue",
    "bluebird": "blue", "smurf": "blue", "ice": "ice blue", "lake": "blue",
    # purple
    "eggplant": "eggplant", "grape": "grape", "plum": "plum", "lavender": "lavender", "amethyst": "amethyst",
    "violet flower": "violet", "royalty": "royal purple", "lilac": "lilac", "orchid": "orchid", "wine": "wine",
    "blackberry": "purple", "beet": "purple", "beetroot": "purple",
    # yellow (grounded on whatever object is nearest in hue)
    "banana": "banana", "lemon": "lemon", "sunflower": "sunflower", "sun": "sunshine yellow",
    "school bus": "yellow", "canary": "canary", "gold": "gold",
}
