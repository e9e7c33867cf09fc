"""The instruction tokenizer (word vocabulary shipped in the repo, byte fallback) and its embedding encoder."""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

import torch
from torch import Tensor, nn

VOCAB_FILE = Path(__file__).with_name("vocab.txt")
PAD_ID, BOS_ID, EOS_ID = 0, 1, 2
BYTE_OFFSET = 3  # ids 3..258 are the 256 byte values
WORD_OFFSET = BYTE_OFFSET + 256
_WORD_RE = re.compile(r"[a-z0-9]+|[^\sa-z0-9]")


class InstructionTokenizer:
    """Deterministic word-level tokenizer with a byte fallback, so any instruction encodes and nothing downloads.

    Lower-cases the text, splits it into alphanumeric words and single punctuation marks, maps a word in the
    vocabulary to its id and spells any other word as its UTF-8 bytes. Sequences are `[BOS] ... [EOS]`,
    truncated and right-padded with `[PAD]` (id 0) to `max_length`.
    """

    def __init__(self, words: Sequence[str]) -> None:
        if len(set(words)) != len(words):
            raise ValueError("vocabulary has duplicate words")
        self.words: tuple[str, ...] = tuple(words)
        self._ids = {w: WORD_OFFSET + i for i, w in enumerate(self.words)}
        self._encoded: dict[str, list[int]] = {}  # a rollout sends the same instruction every tick

    @classmethod
    def from_vocab_text(cls, text: str) -> InstructionTokenizer:
        """One word per line; blank lines and `#` comments are skipped."""
        words = [ln.strip() for ln in text.splitlines()]
        return cls([w for w in words if w and not w.startswith("#")])

    @classmethod
    def shipped(cls) -> InstructionTokenizer:
        """The tokenizer built from the vocabulary file that ships with the package."""
        return cls.from_vocab_text(VOCAB_FILE.read_text(encoding="utf-8"))

    @property
    def vocab_size(self) -> int:
        return WORD_OFFSET + len(self.words)

    @property
    def vocab_text(self) -> str:
        return "\n".join(self.words) + "\n"

    def encode(self, text: str) -> list[int]:
        """Token ids of one instruction, with BOS and EOS, untruncated."""
        ids = [BOS_ID]
        for piece in _WORD_RE.findall(text.lower()):
            word_id = self._ids.get(piece)
            if word_id is not None:
                ids.append(word_id)
            else:
                ids.extend(BYTE_OFFSET + b for b in piece.encode("utf-8"))
        ids.append(EOS_ID)
        return ids

    def __call__(self, texts: Sequence[str], max_length: int) -> tuple[Tensor, Tensor]:
        """Batch-encode instructions.

        Returns:
            tokens: (B, max_length) int64; attention_mask: (B, max_length) bool, True on real tokens.
        """
        tokens = torch.full((len(texts), max_length), PAD_ID, dtype=torch.long)
        for row, text in enumerate(texts):
            ids = self._encoded.get(text)
            if ids is None:
                ids = self.encode(text)
                if len(self._encoded) < 4096:  # bounded: datasets carry a few hundred instructions
                    self._encoded[text] = ids
            if len(ids) > max_length:  # keep the end marker so the encoder sees where text stops
                ids = ids[: max_length - 1] + [EOS_ID]
            tokens[row, : len(ids)] = torch.tensor(ids, dtype=torch.long)
        return tokens, tokens != PAD_ID


class InstructionEncoder(nn.Module):
    """Token embedding + learned position embedding: (B, L) ids -> (B, L, dim) language tokens."""

    def __init__(self, vocab_size: int, max_length: int, dim: int) -> None:
        super().__init__()
        self.token_embedding = nn.Embedding(vocab_size, dim, padding_idx=PAD_ID)
        self.position_embedding = nn.Parameter(torch.zeros(1, max_length, dim))
        nn.init.normal_(self.token_embedding.weight, std=0.02)
        nn.init.normal_(self.position_embedding, std=0.02)
        with torch.no_grad():
            self.token_embedding.weight[PAD_ID].zero_()

    def forward(self, tokens: Tensor) -> Tensor:
        """tokens: (B, L) int64 with L <= max_length -> (B, L, dim)."""
        if tokens.shape[1] > self.position_embedding.shape[1]:
            raise ValueError(
                f"{tokens.shape[1]} language tokens, but the encoder was built for at most "
                f"{self.position_embedding.shape[1]} (tokenizer_max_length)"
            )
        return self.token_embedding(tokens) + self.position_embedding[:, : tokens.shape[1]]
