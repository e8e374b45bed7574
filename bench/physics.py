"""mj_step rate of the humanoid3d model, standing and lying on the ground.

    .venv/bin/python bench/physics.py [--seconds 3]

Standing: the walk clip's first pose held by the position actuators, re-seated every simulated
second so that it stays on its feet. Lying: on its back, settled before timing. The 30 Hz
bound is the rate at which an env could step if physics were all it did.
"""

import argparse
import time

import mujoco

from mimic.characters import load_character
from mimic.motion import load_motion, motion_path


def standing_state(character):
    pose = load_motion(motion_path("walk")).sample_pose(0.0)
    qpos = character.pose_to_qpos(pose)
    return qpos, qpos[7:]  # hinge angles double as the position targets


def lying_state(character):
    qpos, targets = standing_state(character)
    qpos[:3] = [0.0, 0.0, 0.3]
    qpos[3:7] = [1.0, 0.0, 0.0, 0.0]  # clip y-up becomes MuJoCo horizontal: on its back
    return qpos, targets


def measure(character, state, timestep, seconds, reseat):
    model = character.model
    model.opt.timestep = timestep
    data = mujoco.MjData(model)
    qpos0, targets = state
    per_reseat = int(round(1.0 / timestep))

    def reset():
        mujoco.mj_resetData(model, data)
        data.qpos[:] = qpos0
        data.ctrl[:] = targets
        mujoco.mj_forward(model, data)

    reset()
    if not reseat:
        mujoco.mj_step(model, data, nstep=2 * per_reseat)  # settle on the ground
    steps, contacts, start = 0, 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        if reseat:
            reset()
        for _ in range(per_reseat // 4):
            mujoco.mj_step(model, data, nstep=4)
            contacts += data.ncon
        steps += 4 * (per_reseat // 4)
    elapsed = time.perf_counter() - start
    return steps / elapsed, contacts / (steps / 4), float(data.qpos[2])


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=3.0, help="timing per row")
    args = parser.parse_args()
    character = load_character()
    print(f"mujoco {mujoco.__version__}, humanoid3d: nq={character.model.nq} "
          f"nv={character.model.nv} nu={character.model.nu}, implicitfast, position actuators")
    print(f"{'state':9} {'timestep':>9} {'mj_step/s':>10} {'contacts':>9} {'root z':>7} "
          f"{'substeps@30Hz':>14} {'env bound/s':>12}")
    for name, state, reseat in (("standing", standing_state(character), True),
                                ("lying", lying_state(character), False)):
        for hz in (240, 600, 1200):
            rate, ncon, z = measure(character, state, 1.0 / hz, args.seconds, reseat)
            substeps = hz // 30
            print(f"{name:9} {'1/' + str(hz):>9} {rate:10,.0f} {ncon:9.1f} {z:7.2f} "
                  f"{substeps:14d} {rate / substeps:12,.0f}")
    print(f"model default timestep: 1/{round(1 / load_character().model.opt.timestep)} s")


if __name__ == "__main__":
    main()
