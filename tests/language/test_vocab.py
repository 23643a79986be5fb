"""Tokenisation and the word vocabulary."""

import pytest

from moca_sim.errors import InvalidValueError
from moca_sim.language.vocab import SPECIALS, Vocab, tokenize


def test_tokenize_splits_words_numbers_and_punctuation():
    assert tokenize("Pick up the apple.") == ["pick", "up", "the", "apple", "."]
    assert tokenize("Turn left, walk 3.5 steps!") == ["turn", "left", ",", "walk", "3.5", "steps", "!"]
    assert tokenize("  ") == []


def test_build_orders_specials_then_count_then_alphabet():
    vocab = Vocab.build(["b a c", "a c", "c", "d"])
    assert vocab.words == list(SPECIALS) + ["c", "a", "b", "d"]
    assert vocab.words[0] == "<<pad>>" and len(vocab) == 9
    assert Vocab.build(["c", "d", "a c", "b a c"]).words == vocab.words  # order of texts does not matter
    assert Vocab.build(["b a c", "a c", "c", "d"], min_count=2).words == list(SPECIALS) + ["c", "a"]
    with pytest.raises(InvalidValueError, match="min_count"):
        Vocab.build([], min_count=0)


def test_unknown_words_become_unk_and_decode_back():
    vocab = Vocab.build(["pick up the apple ."])
    ids = vocab.encode(tokenize("Pick up the pear.") + ["<<stop>>"])
    assert vocab.decode(ids) == ["pick", "up", "the", "<<unk>>", ".", "<<stop>>"]
    with pytest.raises(InvalidValueError, match="word index 99"):
        vocab.decode([99])


def test_save_load_round_trip(tmp_path):
    vocab = Vocab.build(["Put the mug in the sink.", "Turn on the faucet."])
    vocab.save(tmp_path / "vocab.json")
    loaded = Vocab.load(tmp_path / "vocab.json")
    assert loaded.words == vocab.words and loaded.encode(["mug", "xyz"]) == vocab.encode(["mug", "xyz"])
    (tmp_path / "bad.json").write_text('{"words": ["a"]}')
    with pytest.raises(InvalidValueError, match="special tokens"):
        Vocab.load(tmp_path / "bad.json")
