# %% [markdown]
# # The murex's wall thickness, from Python
#
# A notebook-style script (the `# %%` cells open as a notebook in Jupyter or VS Code): build
# the murex shell, measure its wall thickness, plot the histogram with matplotlib and save a
# picture. Run it as `python murex_thickness.py [OUT_DIR] [--res N]`; it writes
# `murex.vdb`, `thickness_histogram.png` and `murex.png` into OUT_DIR (default: a new
# temporary folder).

# %%
import argparse
import pathlib
import tempfile

import matplotlib

matplotlib.use("Agg")  # files only, no window
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import whorl  # noqa: E402

parser = argparse.ArgumentParser(description="Build the murex, plot its wall thickness, save a picture.")
parser.add_argument("out", nargs="?", type=pathlib.Path, help="output folder")
parser.add_argument("--res", type=int, default=96, help="voxels along the longest side")
args = parser.parse_args()
out = args.out or pathlib.Path(tempfile.mkdtemp(prefix="whorl-murex-"))
out.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## Build
# The built-in murex with its default parameters; `seed` draws its bump jitter and spine
# bends. In a notebook, `model` and `ls` show themselves as pictures.

# %%
model = whorl.Model.builtin("murex", seed=1)
ls = whorl.build(model, res=args.res)
ls.write_vdb(out / "murex.vdb")
print(ls)
print(f"{ls.active_voxels} active voxels, voxel size {ls.voxel_size:.4f}")

# %% [markdown]
# ## Measure
# The local thickness of every interior voxel (the diameter of the largest ball inside the
# wall that holds it), and the report `whorl thickness --report` writes.

# %%
th = whorl.thickness(ls)
rep = th.report
values = th.values
print(f"thickness: min {rep['min']:.3f}, mean {rep['mean']:.3f}, max {rep['max']:.3f} "
      f"over {rep['measured_voxels']} voxels")
for p, v in rep["percentiles"].items():
    print(f"  {p}: {v:.3f}")

# %% [markdown]
# ## Plot the histogram
# The per-voxel values binned by numpy on the report's bin edges, with the report's own
# counts drawn on top as a step line: the same voxels in the same bins, so the two agree.

# %%
edges = [b["lo"] for b in rep["histogram"]] + [rep["histogram"][-1]["hi"]]
counts = np.array([b["count"] for b in rep["histogram"]])
fig, ax = plt.subplots(figsize=(7, 4), dpi=100)
ax.hist(values, bins=edges, color="#c9804f", label="voxels (numpy)")
ax.stairs(counts, edges, color="#333333", label="report histogram")
ax.axvline(rep["mean"], color="#333333", linestyle=":", label=f"mean {rep['mean']:.3f}")
ax.set_xlabel(f"local thickness ({rep['units']} units)")
ax.set_ylabel("voxels")
ax.set_title(f"murex at res {args.res}: wall thickness")
ax.legend()
fig.tight_layout()
fig.savefig(out / "thickness_histogram.png")
plt.close(fig)
numpy_counts, _ = np.histogram(values, bins=edges)
print(f"numpy's and the report's bin counts differ in {int((numpy_counts != counts).sum())} bins")

# %% [markdown]
# ## Look
# A rendered picture of the level set, as an (height, width, 3) uint8 array.

# %%
rgb = ls.render(size=(640, 480), azimuth=35, elevation=25)
plt.imsave(out / "murex.png", rgb)
print(f"wrote {out / 'murex.vdb'}, {out / 'thickness_histogram.png'} and {out / 'murex.png'}")
