"""Benchmark: how bright each scene looks to the policies.

For each texture set (checker, realistic), the env's own eyes (grayscale 128 x 128, as the
policies receive them) at the start poses of the same episode seeds: per pose the mean
luminance of both eyes (0-255), then its mean and standard deviation over the poses, with the
upper and lower image halves (mostly sky and mostly floor) and the share of pure-black pixels
apart. Printed: the values per scene and the realistic / checker ratio of the mean.

    python benchmarks/scene_luminance.py [--poses 20] [--first-seed 1] [--json OUT]
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from flynn.env.robot_env import NavigationEnv

TEXTURES = ("checker", "realistic")


def measure(texture: str, seeds: list[int]) -> dict:
    env = NavigationEnv(texture)
    means, upper, lower, black = [], [], [], []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        eyes = np.stack([obs["left"], obs["right"]]).astype(np.float64)
        half = eyes.shape[1] // 2
        means.append(eyes.mean())
        upper.append(eyes[:, :half].mean())
        lower.append(eyes[:, half:].mean())
        black.append((eyes == 0).mean())
    env.close()
    return {
        "poses": len(seeds),
        "mean": float(np.mean(means)),
        "std": float(np.std(means, ddof=1)),
        "upper_half_mean": float(np.mean(upper)),
        "lower_half_mean": float(np.mean(lower)),
        "black_pixel_share": float(np.mean(black)),
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=20)
    parser.add_argument("--first-seed", type=int, default=1)
    parser.add_argument("--json")
    args = parser.parse_args(argv)
    seeds = list(range(args.first_seed, args.first_seed + args.poses))
    results = {texture: measure(texture, seeds) for texture in TEXTURES}
    for texture, r in results.items():
        print(
            f"{texture:9s} mean luminance {r['mean']:6.1f} +- {r['std']:5.1f} (std over "
            f"{r['poses']} poses); upper half {r['upper_half_mean']:6.1f}, lower half "
            f"{r['lower_half_mean']:6.1f}; black pixels {100 * r['black_pixel_share']:4.1f} %"
        )
    ratio = results["realistic"]["mean"] / results["checker"]["mean"]
    print(f"realistic / checker mean luminance: {ratio:.2f}")
    if args.json:
        with open(args.json, "w") as handle:
            json.dump({**results, "ratio": ratio}, handle, indent=2)
    return results


if __name__ == "__main__":
    main()
