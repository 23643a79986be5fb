"""Language metrics of synthesized instructions: corpus BLEU-4 (NLTK's) and CIDEr-D.

BLEU-4 is :func:`nltk.translate.bleu_score.corpus_bleu` (uniform 1–4-gram weights, brevity penalty, no
smoothing: the number the speaker-follower papers report). CIDEr-D (Vedantam et al. 2015, as the COCO
caption evaluation computes it) has no maintained pip package that runs offline (pycocoevalcap needs Java for
its tokenizer and METEOR, SPICE a download), so it is written here: for n = 1..4, TF-IDF vectors of n-grams
(document frequencies over the references of the corpus being scored), the cosine of candidate and each
reference with the candidate's counts clipped to the reference's and a Gaussian penalty
``exp(−(len_c − len_r)² / (2 σ²))``, σ = 6, averaged over references and n, times 10.
``tests/agents/speaker/test_speaker.py`` checks both on hand-made cases.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence

#: CIDEr-D's length penalty width and scale.
SIGMA, SCALE = 6.0, 10.0


def bleu4(candidates: Sequence[Sequence[str]], references: Sequence[Sequence[Sequence[str]]]) -> float:
    """Corpus BLEU-4 (0–1) of tokenized candidates, each against its tokenized references."""
    import warnings

    from nltk.translate.bleu_score import corpus_bleu

    if not candidates:
        return 0.0
    with warnings.catch_warnings():  # NLTK warns when an n-gram order has no match: the score is then 0, as meant
        warnings.simplefilter("ignore", UserWarning)
        return float(corpus_bleu([list(map(list, r)) for r in references], [list(c) for c in candidates]))


def _ngrams(words: Sequence[str], n: int) -> Counter:
    return Counter(tuple(words[i:i + n]) for i in range(len(words) - n + 1))


def cider_d(candidates: Sequence[Sequence[str]], references: Sequence[Sequence[Sequence[str]]]) -> float:
    """Corpus CIDEr-D (0–10 and a little beyond for a perfect match on rare n-grams: see the module doc)."""
    if not candidates:
        return 0.0
    total = len(candidates)
    scores = []
    df = [Counter() for _ in range(4)]
    for refs in references:
        for n in range(4):
            df[n].update({g for r in refs for g in _ngrams(r, n + 1)})
    log_total = math.log(float(total))

    def vector(words, n):
        counts = _ngrams(words, n + 1)
        vec = {g: c * (log_total - math.log(max(1.0, df[n][g]))) for g, c in counts.items()}
        norm = math.sqrt(sum(v * v for v in vec.values()))
        return vec, norm

    for cand, refs in zip(candidates, references, strict=True):
        per_n = []
        for n in range(4):
            vc, nc = vector(cand, n)
            sims = []
            for ref in refs:
                vr, nr = vector(ref, n)
                dot = sum(min(v, vr[g]) * vr[g] for g, v in vc.items() if g in vr)
                cos = dot / (nc * nr) if nc and nr else 0.0
                sims.append(cos * math.exp(-((len(cand) - len(ref)) ** 2) / (2 * SIGMA**2)))
            per_n.append(sum(sims) / max(len(refs), 1))
        scores.append(sum(per_n) / 4 * SCALE)
    return sum(scores) / total


def language_metrics(candidates: Sequence[Sequence[str]], references: Sequence[Sequence[Sequence[str]]]) -> dict:
    """``{"bleu4": ..., "cider": ...}`` of a corpus of synthesized instructions."""
    return {"bleu4": bleu4(candidates, references), "cider": cider_d(candidates, references)}
