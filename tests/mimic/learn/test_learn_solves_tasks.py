"""PPO and TRPO each solve a small continuous-control task within about a minute."""

from mimic.learn.config import TrainConfig
from mimic.learn.train import train
from mimic.runs.rundir import RunDir


def _solve(doc: dict, path) -> dict:
    cfg = TrainConfig.model_validate(doc)
    result = train(cfg, RunDir(path))
    return result["eval"]["return"]


def test_ppo_balances_the_inverted_pendulum(config_doc, tmp_path):
    doc = config_doc("ppo_inverted_pendulum.yaml")
    doc.update(iterations=25, eval_episodes=3)
    ret = _solve(doc, tmp_path)
    assert ret["mean"] >= 950, ret  # 1000 = upright for the whole 1000-step episode
    rows = RunDir(tmp_path).read_metrics()
    assert rows[0]["episode_return"] < 20  # it really learned: a random policy falls at once


def test_trpo_balances_the_inverted_pendulum(config_doc, tmp_path):
    doc = config_doc("trpo_inverted_pendulum.yaml")
    doc.update(iterations=30, eval_episodes=3)
    ret = _solve(doc, tmp_path)
    assert ret["mean"] >= 950, ret
    rows = RunDir(tmp_path).read_metrics()
    assert max(r["kl"] for r in rows) <= doc["algo"]["max_kl"]  # every step in the region
