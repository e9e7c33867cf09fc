"""The shipped instruction tokenizer: deterministic, total (any text encodes), and saved with the checkpoint."""

from __future__ import annotations

import torch
from lerobot.processor import PolicyProcessorPipeline

from pipeline.policies.dexvla import InstructionTokenizer, InstructionTokenizerProcessorStep
from pipeline.policies.dexvla.language import BOS_ID, EOS_ID, PAD_ID, WORD_OFFSET


def test_known_words_are_single_tokens_and_unknown_words_spell_out_as_bytes() -> None:
    tok = InstructionTokenizer.shipped()
    ids = tok.encode("Pick up the RED mug")
    assert ids[0] == BOS_ID and ids[-1] == EOS_ID and len(ids) == 2 + 5
    assert all(i >= WORD_OFFSET for i in ids[1:-1])
    odd = tok.encode("grasp the zorblax")
    assert len(odd) == 2 + 2 + len("zorblax")  # unknown word -> one token per UTF-8 byte
    assert tok.encode("grasp the zorblax") == odd  # deterministic


def test_batches_are_padded_masked_and_truncated_keeping_the_end_marker() -> None:
    tok = InstructionTokenizer.shipped()
    tokens, mask = tok(
        ["pick up the cup", "place the yellow banana in the bin next to the red mug please"], max_length=8
    )
    assert tokens.shape == (2, 8) and tokens.dtype == torch.long and mask.dtype == torch.bool
    assert mask[0].tolist() == [True] * 6 + [False] * 2 and (tokens[0, 6:] == PAD_ID).all()
    assert mask[1].all() and tokens[1, -1] == EOS_ID


def test_vocabulary_travels_with_the_saved_processor(tmp_path) -> None:
    custom = InstructionTokenizer(["grasp", "widget"])
    step = InstructionTokenizerProcessorStep(max_length=6, tokenizer=custom)
    pipeline = PolicyProcessorPipeline(steps=[step], name="policy_preprocessor")
    pipeline.save_pretrained(tmp_path)
    loaded = PolicyProcessorPipeline.from_pretrained(tmp_path, config_filename="policy_preprocessor.json")
    restored = loaded.steps[0]
    assert isinstance(restored, InstructionTokenizerProcessorStep)
    assert restored.tokenizer.words == ("grasp", "widget")  # not the shipped vocabulary
    out = loaded({"observation.state": torch.zeros(1, 3), "task": ["grasp widget"]})
    assert out["observation.language.tokens"][0, :4].tolist() == [
        BOS_ID,
        WORD_OFFSET,
        WORD_OFFSET + 1,
        EOS_ID,
    ]
