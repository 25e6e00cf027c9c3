import pytest

RING_OBJECTS = ["red", "green", "blue", "orange", "purple"]


@pytest.fixture(scope="module")
def parser():
    """The parser as padl's commands build it: MiniLM, the ring's five blocks, and the skill check
    on the shipped dataset's captions."""
    from padl.control.parser import CommandParser, make_backend
    from padl.control.skills import SkillVocabulary

    backend = make_backend("minilm")
    return CommandParser(RING_OBJECTS, backend, SkillVocabulary.from_dataset(None, backend.encoder))
