import attrs
import pytest

from splice_core import InvalidValueError, PartIndexError, UnknownLabelError, select_parts
from splice_core.selection import normalize_selector
from tests.strategies import small_chair


def test_select_by_index_label_and_all():
    shape = small_chair()
    assert select_parts(shape, normalize_selector("leg")) == (2, 3)
    assert select_parts(shape, normalize_selector([0, "leg", -1])) == (0, 2, 3)
    assert select_parts(shape, normalize_selector("*")) == (0, 1, 2, 3)
    assert select_parts(shape, normalize_selector("1")) == (1,)  # digits from a command line


def test_select_errors():
    shape = small_chair()
    with pytest.raises(UnknownLabelError, match="no valid part is labelled 'wheel'; labels in this shape"):
        select_parts(shape, ("wheel",))
    with pytest.raises(PartIndexError, match="out of range"):
        select_parts(shape, (9,))
    deleted = shape.replace_parts({2: attrs.evolve(shape.parts[2], valid=False)})
    with pytest.raises(PartIndexError, match="part 2 is deleted"):
        select_parts(deleted, (2,))
    assert select_parts(deleted, ("leg",)) == (3,)
    for bad in ([], [True], [1.5], [None], 3.2):
        with pytest.raises(InvalidValueError, match="parts"):
            normalize_selector(bad)
