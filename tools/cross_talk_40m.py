"""The NGS pyramid's residual noise model with its cross-talk on a prediction system (issue 21).

The 40 m prediction runs the NGS pyramid's residual model with diagonal optical gains
(``predictions.noise_model.cross_talk: false``): its cross-talk needs the diffractive Jacobian of
4000 modes about the residual (~20 min on one core) and a 4000 × 4000 eigen-decomposition per
iteration. This tool solves it outside the pipeline, from a full run's datasets, with the same
classes and config slice as rule ``prediction_noise_model`` (read from its dataset), and prints:

- the model's first-order noiseless residual (fit − a/g_i) and the loop's operating point
  (:meth:`lgswfs.loop.residual_model.ResidualNoiseModel.operating_point`), their variances;
- the smallest real parts of the eigenvalues of the response about the operating point (a
  negative one: a loop the model calls unstable);
- the noise, rad², at each magnitude asked for, with the cross-talk.

Compare with ``results/predictions/loops/<system>_pwfs_ngs.nc`` (``snakemake prediction_loops``).

Usage: ``python tools/cross_talk_40m.py [--system 40m] [--results results] [--threads 2]
--magnitudes 13 14``. At 40 m: 22 min for the Jacobian, then 25–40 min per magnitude on a
loaded machine (one core).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from lgswfs.optics.photometry import photons
from lgswfs.pipeline.datasets import open_dataset
from lgswfs.stages import noise_model
from lgswfs.stages.common import aperture_of
from lgswfs.stages.loops import seed_stream


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--system", default="40m", help="telescope of the prediction system")
    ap.add_argument("--results", default="results")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--magnitudes", type=float, nargs="+", required=True)
    args = ap.parse_args()
    res = args.results.rstrip("/")
    t0 = time.time()
    ds = open_dataset(f"{res}/predictions/noise_model/pwfs_ngs_{args.system}.nc")
    cfg = json.loads(ds.attrs["lgswfs_config"])
    cfg["noise_model"]["cross_talk"] = True
    modes = open_dataset(f"{res}/modes/{cfg['system']}.nc")
    sens = open_dataset(f"{res}/sensitivity/pwfs_{args.system}_ngs.nc")
    rm = noise_model.residual_model("pwfs_ngs", cfg, modes, {"sensitivity": sens}, args.threads)
    n = rm.n_controlled
    zero = np.zeros((rm.fitting.shape[0], 1, n))
    first = rm._fixed_point(np.inf, 0.0, zero, 0.01, 20, None)
    r1 = rm.residuals(first.optical_gains, np.zeros(n), zero)
    print(f"built in {time.time() - t0:.0f} s; fitting residual {rm.fitting_variance():.3f} rad²")
    print(f"first-order noiseless residual: {np.mean([np.var(r[rm.pupil]) for r in r1]):.3f} rad²")
    xt = rm.cross_talk()  # about the operating point
    e = xt.operating_point
    op = rm._residuals(e, np.zeros_like(e), zero)
    lam = np.concatenate([np.linalg.eigvals(G) for G in xt.responses])
    print(
        f"operating point: {np.mean([np.var(r[rm.pupil]) for r in op]):.3f} rad²; response's "
        f"smallest real parts {np.round(np.sort(lam.real)[:4], 4).tolist()}, mean diagonal "
        f"{np.mean(np.diagonal(xt.responses, axis1=1, axis2=2)):.3f} ({time.time() - t0:.0f} s)"
    )
    nm = cfg["noise_model"]
    for m in args.magnitudes:
        n_ph = float(photons(cfg["photometry"], [m], aperture_of(modes))[0])
        rng = np.random.default_rng(seed_stream(nm["seed"], "noise_model", cfg["system"], m))
        st = rm.solve(n_ph, cfg["ron_electrons"], rng, nm["tolerance"], nm["max_iterations"])
        print(
            f"m = {m:g}: noise {st.noise.sum():.4f} rad² with the cross-talk "
            f"({'converged' if st.converged else 'NOT converged'}, {st.iterations} iterations, "
            f"mean optical gain {st.optical_gains.mean():.3f}; {time.time() - t0:.0f} s)"
        )


if __name__ == "__main__":
    main()
