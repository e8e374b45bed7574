import numpy as np
import pytest

from mimic.learn.gae import gae_advantages


def td_lambda_by_definition(r, v, v_next, terminated, gamma, lam):
    """Eq. 1.5 literally for one episode: (1-λ) Σ_n λ^(n-1) R^n_t, the tail weight λ^(T-t-1)
    on the full return; V(s_T) bootstraps unless the episode terminated."""
    n = len(r)
    out = []
    for t in range(n):

        def n_step(k, t=t):
            ret = sum(gamma**i * r[t + i] for i in range(k))
            end = t + k - 1
            boot = 0.0 if (end == n - 1 and terminated) else (v_next[end])
            return ret + gamma**k * boot

        horizon = n - t
        val = (1 - lam) * sum(lam ** (k - 1) * n_step(k) for k in range(1, horizon))
        out.append(val + lam ** (horizon - 1) * n_step(horizon))
    return np.array(out)


def test_hand_computed_two_steps_terminated():
    # γ = 0.5, λ = 0.5; r = (1, 2), V = (0.5, 1.0), fall after step 2
    # δ1 = 2 + 0 - 1 = 1;  δ0 = 1 + 0.5·1.0 - 0.5 = 1;  Â0 = δ0 + γλ·δ1 = 1.25
    adv, ret = gae_advantages(
        np.array([1.0, 2.0]),
        np.array([0.5, 1.0]),
        np.array([1.0, 9.0]),
        np.array([False, True]),
        np.array([False, True]),
        0.5,
        0.5,
    )
    np.testing.assert_allclose(adv, [1.25, 1.0])
    np.testing.assert_allclose(ret, [1.75, 2.0])


def test_truncation_bootstraps_and_termination_does_not():
    kw = dict(
        rewards=np.array([1.0]),
        values=np.array([0.0]),
        next_values=np.array([10.0]),
        gamma=0.9,
        lam=0.95,
    )
    _, trunc = gae_advantages(**kw, terminated=np.array([False]), episode_end=np.array([True]))
    _, term = gae_advantages(**kw, terminated=np.array([True]), episode_end=np.array([True]))
    assert trunc[0] == pytest.approx(1.0 + 0.9 * 10.0)
    assert term[0] == pytest.approx(1.0)


def test_recursion_stops_at_episode_boundaries():
    r = np.array([1.0, 1.0, 5.0, 5.0])
    v = np.zeros(4)
    end = np.array([False, True, False, True])
    term = np.array([False, True, False, True])
    adv, _ = gae_advantages(r, v, np.zeros(4), term, end, 0.9, 1.0)
    np.testing.assert_allclose(adv, [1.9, 1.0, 9.5, 5.0])  # episode 2 never leaks into 1


@pytest.mark.parametrize("terminated", [True, False])
def test_matches_the_lambda_weighted_n_step_returns(terminated):
    rng = np.random.default_rng(3)
    n, gamma, lam = 7, 0.95, 0.8
    r, v, v_next = rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)
    v_next[:-1] = v[1:]  # within an episode V(s'_t) is V(s_{t+1})
    term = np.zeros(n, bool)
    term[-1] = terminated
    end = np.zeros(n, bool)
    end[-1] = True
    adv, ret = gae_advantages(r, v, v_next, term, end, gamma, lam)
    np.testing.assert_allclose(ret, td_lambda_by_definition(r, v, v_next, terminated, gamma, lam))
    np.testing.assert_allclose(adv, ret - v)


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="values has 1 entries, rewards has 2"):
        gae_advantages(np.zeros(2), np.zeros(1), np.zeros(2), np.zeros(2), np.zeros(2), 0.9, 0.9)
    with pytest.raises(ValueError, match="terminated step must also be marked"):
        gae_advantages(np.zeros(1), np.zeros(1), np.zeros(1), np.ones(1), np.zeros(1), 0.9, 0.9)
