"""Writes the CSV files of this folder from the MATLAB files of luizpancini/BL-DSM-JFS-2021.

    .venv/bin/python data/mcalister1982/extract_frames.py --repo REPO [--out DIR] [--plot PNG] FRAME ...

Reads `NASA Data/frame_<FRAME>.mat` at the repository's HEAD (`git -C REPO show`; REPO is a clone of
https://github.com/luizpancini/BL-DSM-JFS-2021, with a work tree or bare) and writes
frame<FRAME>_cl.csv, _cm.csv, _cd.csv: the digitized points in the order digitized, alpha in
degrees as stored, the coefficient, both rounded to 4 decimals; the header line gives M, k and
the motion alpha_0 + delta_alpha sin(k tau) (stored in radians, written in degrees). With --plot,
a picture of every frame's three loops, to look at before trusting a digitization.
Exit 0 done, 1 a frame could not be read, 2 a bad argument.
"""

from __future__ import annotations

import io
import math
import pathlib
import subprocess
import sys

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1] / "python"))

from dynstall.cli import ArgumentParser, fail, prog_name  # noqa: E402

PROG = prog_name("data/mcalister1982/extract_frames.py")
COEFS = ("cl", "cm", "cd")


def read_frame(repo: str, frame: str) -> dict:
    """The frame's MATLAB structure (scipy.io.loadmat, squeeze_me) from the repository's HEAD."""
    from scipy.io import loadmat

    p = subprocess.run(["git", "-C", repo, "show", f"HEAD:NASA Data/frame_{frame}.mat"],
                       capture_output=True)
    if p.returncode != 0:
        raise RuntimeError(f"frame {frame}: {p.stderr.decode(errors='replace').strip()}")
    return loadmat(io.BytesIO(p.stdout), squeeze_me=True)


def csv_text(frame: str, d: dict, coef: str) -> str:
    head = (f"# McAlister et al. 1982 (NASA TM-84245), NACA 0012, frame {frame}: M={float(d['M']):.3f}, "
            f"k={float(d['k']):.3f}, alpha = {math.degrees(float(d['alpha_0'])):.2f} + "
            f"{math.degrees(float(d['delta_alpha'])):.2f} sin(k tau) deg\n"
            f"# digitized loop points, in the order digitized; columns: alpha_deg, {coef}\n"
            f"alpha_deg,{coef}\n")
    rows = "".join(f"{a:.4f},{v:.4f}\n" for a, v in zip(d[f"alpha_exp_{coef}"], d[f"{coef}_exp"]))
    return head + rows


def plot(frames: dict, path: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(frames), 3, figsize=(12, 2.6 * len(frames)), squeeze=False)
    for row, (frame, d) in zip(axes, frames.items()):
        for ax, c in zip(row, COEFS):
            a, v = d[f"alpha_exp_{c}"], d[f"{c}_exp"]
            ax.plot(a, v, "-", color="0.7", lw=0.8)
            ax.plot(a, v, "o", ms=3)
            ax.plot(a[:1], v[:1], "s", color="r", ms=5)  # the first point digitized
            ax.set_title(f"{frame}: M {float(d['M']):.3f}, k {float(d['k']):.3f}, "
                         f"{math.degrees(float(d['alpha_0'])):.1f} +- {math.degrees(float(d['delta_alpha'])):.1f} deg"
                         f" ({c.upper()}, {len(a)} pts)", fontsize=8)
            ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv=None) -> int:
    ap = ArgumentParser(prog=PROG, description="Write McAlister et al. (1982) frames of "
                        "luizpancini/BL-DSM-JFS-2021 as the CSV files of data/mcalister1982/.")
    ap.add_argument("frames", nargs="+", metavar="FRAME", help="frame numbers, e.g. 9208")
    ap.add_argument("--repo", required=True, help="a clone of luizpancini/BL-DSM-JFS-2021 (work tree or bare)")
    ap.add_argument("--out", default=str(HERE), help="folder the CSV files are written to")
    ap.add_argument("--plot", default="", help="PNG of the frames' loops written here; '' for none")
    args = ap.parse_args(argv)
    for f in args.frames:
        if not f.isdigit():
            ap.bad("FRAME", f"{f!r}: a frame number (digits)")
    if not pathlib.Path(args.repo).is_dir():
        ap.bad("--repo", f"{args.repo}: no such directory")
    ap.arguments_checked()
    try:
        frames = {f: read_frame(args.repo, f) for f in args.frames}
    except RuntimeError as e:
        return fail(ap.prog, str(e))
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for f, d in frames.items():
        for c in COEFS:
            (out / f"frame{f}_{c}.csv").write_text(csv_text(f, d, c))
        print(f"frame {f}: {', '.join(str(out / f'frame{f}_{c}.csv') for c in COEFS)}")
    if args.plot:
        plot(frames, args.plot)
        print(f"plot: {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
