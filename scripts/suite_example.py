"""mjarm.suite tour: load every environment, run a random and the source's policy, render one episode.

For each (domain, task) of ``mjarm.suite.ALL_TASKS``: one episode under a uniform-random policy
(within the action bounds; ±RANDOM_ACTION_SCALE where the source gives no limit) and one under the
source's own controller as a policy (``<domain>.thesis_policy``: the seed-000 curve follower, the
seed-002 computed torque + inverse hydraulics, the seed-001 Slotine-Li law, the seed-004 speed loop;
the pogo's source has no controller, so it is mjarm's balance law).  Then the rectangular unit step
under the thesis policy is rendered with ``physics.render`` (OSMesa) to ``<out>/rectangular_unit_step.mp4``
and a poster PNG.

    MUJOCO_GL=osmesa python scripts/suite_example.py [--out DIR] [--quick]

``--quick``: 20 control steps per episode and a 5-frame render (what CI runs).
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "osmesa")
os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

import numpy as np  # noqa: E402

from mjarm import suite  # noqa: E402

QUICK_STEPS = 20


def episode(env, policy, *, on_step=None) -> dict:
    ts = env.reset()
    ret, n = 0.0, 0
    while not ts.last():
        ts = env.step(policy(ts))
        ret += ts.reward
        n += 1
        if on_step is not None:
            on_step(env, n)
    return {"steps": n, "return": ret, "mean_reward": ret / max(n, 1), "final_reward": ts.reward,
            "ended": "terminated (discount 0)" if ts.discount == 0.0 else "time limit"}


def load(domain, task, quick):
    env = suite.load(domain, task)
    if quick:
        env = suite.load(domain, task, environment_kwargs={"time_limit": QUICK_STEPS * env.control_timestep()})
    return env


def render_episode(out: Path, quick: bool) -> dict:
    """The rectangular unit step under the thesis policy, every 2 ms (quick: 5 frames), camera 'overview'."""
    import imageio_ffmpeg
    import mediapy
    from mjarm.suite import rectangular as R
    env = load("rectangular", "unit_step", quick)
    every = 5 if quick else 200                      # control steps between frames (200 × 10 µs = 2 ms)
    pol = R.thesis_policy(env)
    ts = env.reset()
    frames = [env.physics.render(height=240, width=320, camera_id="overview")]
    n = 0
    while not ts.last():
        ts = env.step(pol(ts))
        n += 1
        if n % every == 0:
            frames.append(env.physics.render(height=240, width=320, camera_id="overview"))
    env.physics.free()
    out.mkdir(parents=True, exist_ok=True)
    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    path = out / "rectangular_unit_step.mp4"
    mediapy.write_video(str(path), frames, fps=10)
    poster = out / "rectangular_unit_step.png"
    mediapy.write_image(str(poster), frames[-1])
    return {"video": str(path), "poster": str(poster), "frames": len(frames)}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="suite_example_out", help="directory for the render")
    ap.add_argument("--quick", action="store_true", help=f"{QUICK_STEPS} control steps per episode, 5-frame render")
    ap.add_argument("--json", action="store_true", help="print the summary as JSON")
    args = ap.parse_args(argv)
    summary = {}
    for domain, task in suite.ALL_TASKS:
        mod = suite.domain(domain)
        row = {}
        for name in ("random", "source policy"):
            env = load(domain, task, args.quick)
            if name == "random":
                spec = env.action_spec()
                scale = getattr(mod, "RANDOM_ACTION_SCALE", None)
                lo = getattr(spec, "minimum", None)
                if lo is None:                       # unbounded input: explore within ±RANDOM_ACTION_SCALE
                    lo, hi = -np.full(spec.shape, scale), np.full(spec.shape, scale)
                else:
                    hi = spec.maximum
                rng = np.random.RandomState(0)
                policy = lambda ts, lo=lo, hi=hi, rng=rng: rng.uniform(lo, hi)  # noqa: E731
            else:
                policy = mod.thesis_policy(env)
            t0 = time.perf_counter()
            row[name] = episode(env, policy)
            row[name]["wall_s"] = round(time.perf_counter() - t0, 3)
        summary[f"{domain}/{task}"] = row
        rnd = row["random"]
        print(f"{domain:12s} {task:13s}  random: mean reward {rnd['mean_reward']:.3f} ({rnd['ended']})"
              f"   source policy: mean reward {row['source policy']['mean_reward']:.3f}, final "
              f"{row['source policy']['final_reward']:.3f} ({row['source policy']['ended']})")
    summary["render"] = render_episode(Path(args.out), args.quick)
    print(f"rendered {summary['render']['frames']} frames to {summary['render']['video']}")
    if args.json:
        print(json.dumps(summary, indent=1))
    return summary


if __name__ == "__main__":
    main()
