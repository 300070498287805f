"""The two estimators of the feature analyses on data whose answer is known: ridge R^2 against the
theoretical value of a linear signal in noise, MINE against the mutual information of correlated
Gaussians."""

import numpy as np
import pytest

from point_lerobot.analysis.mine import correlated_gaussians, episode_folds, estimate_mi, gaussian_mi_nats
from point_lerobot.analysis.position_probe import r2_scores, ridge_predictions, ridge_r2
from point_lerobot.analysis.rollouts import episode_split

pytestmark = pytest.mark.usefixtures("one_torch_thread")

POSITION_VARIANCE = 1 / 3
"""Variance of a coordinate uniform in [-1, 1], as positions in the arena."""


def linear_features(seed: int, n: int = 10_000, dims: int = 32, gain: float = 0.4, episodes: int = 100):
    rng = np.random.default_rng(seed)
    positions = rng.uniform(-1, 1, (n, 2))
    mixing = gain * rng.standard_normal((2, dims))
    features = positions @ mixing + rng.standard_normal((n, dims))  # unit noise
    return features, positions, mixing, np.repeat(np.arange(episodes), n // episodes)


def theoretical_r2(mixing: np.ndarray) -> np.ndarray:
    """R^2 of the best linear prediction of p from z = p A + e (unit noise): 1 - diag(posterior cov) / var,
    posterior cov = (I / var + A A^T)^-1; it holds for any p with this covariance."""
    posterior = np.linalg.inv(np.eye(2) / POSITION_VARIANCE + mixing @ mixing.T)
    return 1 - np.diag(posterior) / POSITION_VARIANCE


@pytest.mark.parametrize("seed", [0, 1])
def test_ridge_r2_matches_the_theoretical_value_of_a_linear_signal(seed):
    features, positions, mixing, episodes = linear_features(seed)
    fit = ridge_r2(features, positions, episodes)
    expected = theoretical_r2(mixing)
    assert 0.4 < expected.min() and expected.max() < 0.8  # neither trivial nor perfect
    np.testing.assert_allclose(fit["r2"], expected, atol=0.03)
    assert fit["train_frames"] + fit["test_frames"] == len(features)


def test_ridge_r2_of_pure_noise_is_near_zero_or_below():
    features, positions, _, episodes = linear_features(0)
    noise = np.random.default_rng(5).standard_normal(features.shape)
    r2 = ridge_r2(noise, positions, episodes)["r2"]
    assert np.all(r2 < 0.01) and np.all(r2 > -0.1)


def test_a_relu_that_rarely_fires_in_training_does_not_swamp_the_fit():
    """Dead and nearly dead ReLUs are common in trained encoders: a unit silent on all but 2 training frames
    and active on held-out ones must not turn the held-out predictions into noise."""
    features, positions, mixing, episodes = linear_features(0)
    train, _ = episode_split(episodes)
    rare = np.where(train, 0.0, 50.0)
    rare[np.flatnonzero(train)[:2]] = 1e-3
    fit = ridge_r2(np.column_stack([features, rare, np.zeros(len(features))]), positions, episodes)
    np.testing.assert_allclose(fit["r2"], theoretical_r2(mixing), atol=0.05)


def test_ridge_with_no_penalty_is_least_squares():
    rng = np.random.default_rng(0)
    x, y = rng.standard_normal((200, 5)), rng.standard_normal((200, 2))
    predicted = ridge_predictions(x, y, x, np.array([0.0]))[0]
    design = np.c_[x, np.ones(len(x))]
    expected = design @ np.linalg.lstsq(design, y, rcond=None)[0]
    np.testing.assert_allclose(predicted, expected, atol=1e-8)
    assert np.allclose(r2_scores(y, y), 1.0)
    assert np.isnan(r2_scores(np.ones((3, 1)), np.zeros((3, 1)))[0])  # undefined without variance


def test_the_split_holds_out_whole_episodes():
    episodes = np.repeat(np.arange(10), 7)
    train, test = episode_split(episodes, 0.2)
    assert not set(episodes[train]) & set(episodes[test])
    assert len(set(episodes[test])) == 2 and train.sum() + test.sum() == len(episodes)
    with pytest.raises(ValueError, match="at least 2 episodes"):
        episode_split(np.zeros(5), 0.2)


MINE_SETTINGS = {"steps": 600, "batch_size": 512, "hidden": 64, "lr": 3e-3}


def test_mine_recovers_the_mutual_information_of_correlated_gaussians():
    """Two coordinate pairs with correlation 0.9: I = -ln(1 - 0.81) = 1.66 nats = 2.40 bits."""
    x, z = correlated_gaussians(8000, rho=0.9, dims=2, seed=0)
    estimate = estimate_mi(x, z, **MINE_SETTINGS)
    truth = gaussian_mi_nats(0.9, 2)
    assert abs(estimate["nats"] - truth) < 0.1 * truth, (estimate, truth)
    assert estimate["bits"] == pytest.approx(estimate["nats"] / np.log(2))
    assert estimate["test_pairs"] == 8000 and all(step > 0 for step in estimate["best_steps"])
    assert estimate["bits"] == pytest.approx(np.mean(estimate["fold_bits"]), abs=1e-3)


def test_mine_finds_nothing_between_independent_variables():
    x, z = correlated_gaussians(4000, rho=0.0, dims=2, seed=1)
    estimate = estimate_mi(x, z, **{**MINE_SETTINGS, "steps": 3000}, patience=2)
    assert abs(estimate["bits"]) < 0.1
    assert max(estimate["steps_run"]) < 3000  # nothing to learn: the validation bound stops improving


def test_mine_folds_test_every_episode_once():
    episodes = np.repeat(np.arange(12), 5)
    folds = episode_folds(episodes, 4, seed=0)
    assert sum(fold.astype(int) for fold in folds).tolist() == [1] * len(episodes)
    assert all(not set(episodes[fold]) & set(episodes[~fold]) for fold in folds)
    with pytest.raises(ValueError, match="`folds` must be between 2 and the number of episodes"):
        estimate_mi(np.zeros((60, 1)), np.zeros((60, 1)), episodes, folds=13)
