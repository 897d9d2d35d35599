"""The motor skill layer: a learned physics tracker that makes a boxer follow any clip.

    reference.py   the clips it learns to follow, at the policy rate, with body positions and
                   centre of mass per frame, and where each is placed in the arena
    features.py    its observation (own raw state + the reference's next frames) and the
                   residual mapping to PD targets: pure torch, exported into the ONNX graph
    reward.py      DeepMimic's tracking terms and the early-termination rule
    env.py         both boxers of the arena tracking clips, pushed, with per-fighter episodes
    agent.py       PPO with one actor and one critic shared by both boxers (one character)

`trainer/train.py --config trainer/configs/tracker.toml` trains it (`run.kind = "tracker"`).
"""
