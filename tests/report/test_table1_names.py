"""Table I names its plans in words throughout (the paper's "First", "Second", ...)."""

from __future__ import annotations

import pytest

from uuvplan.report.table1 import ordinal_word


@pytest.mark.parametrize(("n", "word"), [(1, "First"), (2, "Second"), (3, "Third"), (10, "Tenth"), (11, "Eleventh"),
                                         (12, "Twelfth"), (20, "Twentieth"), (21, "Twenty-first"),
                                         (45, "Forty-fifth"), (100, "One hundredth"),
                                         (103, "One hundred and third")])
def test_ordinal_words(n, word):
    assert ordinal_word(n) == word


def test_no_numbers_among_the_first_hundred():
    words = [ordinal_word(n) for n in range(1, 101)]
    assert not any(ch.isdigit() for w in words for ch in w)
    assert len(set(words)) == 100
