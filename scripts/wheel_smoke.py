"""Smoke test of an installed gzmp wheel (run outside the source tree, without cargo)."""

from __future__ import annotations

import pathlib
import subprocess
import tempfile

import numpy as np

import gzmp
import gzmp.experiments
import gzmp.models

assert "site-packages" in gzmp.__file__, f"not the installed wheel: {gzmp.__file__}"
assert pathlib.Path(gzmp.__file__).with_name("_gzmp.pyi").is_file(), "stubs missing"
assert pathlib.Path(gzmp.__file__).with_name("py.typed").is_file(), "py.typed missing"
urdf = gzmp.models.biped12_path()
assert urdf.is_file() and "site-packages" in str(urdf), urdf
model = gzmp.models.biped12()
assert abs(model.mass - 16.424) < 1e-12, model.mass
plan = gzmp.FootstepPlan(n_steps=3)
gen = gzmp.Generator("general", dt=0.005, com_height=0.27, mass=model.mass)
traj = gen.run(plan.zmp_reference(gen.dt))
assert np.abs(traj.zmp - traj.zmp_ref).max() < 0.01
log = gzmp.run(gzmp.experiments.configuration("general_predicted", n_steps=1))
metrics = log.metrics
assert not metrics["fell"], metrics["stop_reason"]
with tempfile.TemporaryDirectory() as tmp:
    toml = pathlib.Path(tmp, "walk.toml")
    toml.write_text('[plan]\nn_steps = 2\n[generator]\nmodel = "table_cart"\n')
    out = subprocess.run(
        ["gzmp", "plan", str(toml), "--out", str(pathlib.Path(tmp, "traj.npz"))],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert "max |p - p_d|" in out, out
    assert np.load(pathlib.Path(tmp, "traj.npz"))["com"].shape[1] == 2
print(
    f"wheel OK: gzmp {gzmp.__version__} from {pathlib.Path(gzmp.__file__).parent}, "
    f"1-step walk ZMP error RMS {1e3 * metrics['zmp_error_rms_m']:.2f} mm, urdf {urdf}"
)
