"""The Seq2Seq+PM baseline of ALFRED (Shridhar et al. 2020) that MOCA compares against.

- ``model``: :class:`Seq2SeqConfig`, :class:`Seq2Seq` (one encoder over goal and instructions, one
  decoder for the action, a class-agnostic interaction mask and the progress monitors).
"""

from agents.seq2seq.model import DotAttention, Seq2Seq, Seq2SeqConfig, Seq2SeqState, VisualEncoder

__all__ = ["DotAttention", "Seq2Seq", "Seq2SeqConfig", "Seq2SeqState", "VisualEncoder"]
