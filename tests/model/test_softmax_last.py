"""The written-out softmax over parts agrees with torch's for every part count and score range."""

from __future__ import annotations

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from splice_neural.model.attention import CPU_SOFTMAX_LANES, MASKED_SCORE, softmax_last, softmax_with_null


@settings(max_examples=40, deadline=None)
@given(parts=st.integers(1, 40), spread=st.sampled_from([1.0, 30.0, 2000.0]), seed=st.integers(0, 10_000))
def test_matches_torch_softmax(parts: int, spread: float, seed: int) -> None:
    generator = torch.Generator().manual_seed(seed)
    scores = torch.randn(2, 33, 8, parts, generator=generator) * spread
    expected = torch.softmax(scores, dim=-1)
    got = softmax_last(scores.clone())
    torch.testing.assert_close(got, expected, atol=1e-6, rtol=1e-5)


@pytest.mark.parametrize("parts", [3, 19])
def test_masked_parts_get_no_weight_and_a_fully_masked_row_stays_finite(parts: int) -> None:
    scores = torch.randn(1, 5, 2, parts)
    scores[..., 0] = MASKED_SCORE
    weights = softmax_last(scores.clone())
    assert torch.all(weights[..., 0] <= 1e-34)  # e^-80 at most (the clamp), not a real weight
    torch.testing.assert_close(weights.sum(-1), torch.ones(1, 5, 2))
    everything_masked = softmax_last(torch.full((1, 4, 2, parts), MASKED_SCORE))
    torch.testing.assert_close(everything_masked, torch.full_like(everything_masked, 1.0 / parts))


def test_gradient_matches_torch_softmax() -> None:
    scores = torch.randn(1, 7, 8, 5, requires_grad=True)
    upstream = torch.randn(1, 7, 8, 5)
    (softmax_last(scores) * upstream).sum().backward()
    ours = scores.grad.clone()
    scores.grad = None
    (torch.softmax(scores, dim=-1) * upstream).sum().backward()
    torch.testing.assert_close(ours, scores.grad)


@settings(max_examples=30, deadline=None)
@given(parts=st.integers(1, 20), spread=st.sampled_from([1.0, 30.0, 2000.0]), seed=st.integers(0, 10_000))
def test_the_softmax_with_a_null_key_matches_torch_softmax_of_both(parts: int, spread: float, seed: int) -> None:
    generator = torch.Generator().manual_seed(seed)
    scores = torch.randn(2, 33, 4, parts, generator=generator) * spread
    scores[0, :5, :, 0] = MASKED_SCORE
    null = torch.randn(2, 33, 4, 1, generator=generator) * spread
    expected = torch.softmax(torch.cat([scores, null], dim=-1), dim=-1)
    weights, null_weight = softmax_with_null(scores.clone(), null.clone())
    torch.testing.assert_close(weights, expected[..., :-1], atol=1e-6, rtol=1e-5)
    torch.testing.assert_close(null_weight, expected[..., -1:], atol=1e-6, rtol=1e-5)
    if parts + 1 < CPU_SOFTMAX_LANES:  # the written-out one; torch's returns a slice of both
        assert weights.is_contiguous()
