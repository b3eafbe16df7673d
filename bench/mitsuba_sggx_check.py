"""Does Mitsuba 3's sggx phase function sample the distribution that its eval_pdf() describes?

For a fiber-like SGGX matrix S = g^2 f f^T + I - f f^T and an incident direction wi, 200 000
directions from PhaseFunction.sample() are binned on the sphere (40 cos(theta) x 80 phi bins)
and compared, by Pearson's chi-square over the bins expecting more than 5 samples, with the
integral of eval_pdf() over each bin (3x3 midpoint subsamples). knitrender's own SGGX passes
the same kind of test (tests/render_test.cpp). Run with the venv that bench/mitsuba-venv.sh
sets up: build/mitsuba-venv/bin/python bench/mitsuba_sggx_check.py
"""
import numpy as np
import mitsuba as mi

mi.set_variant("scalar_rgb")


def check(f, wi, g=0.25, n=200000, nb_t=40, nb_p=80, seed=1):
    f = np.asarray(f, float) / np.linalg.norm(f)
    wi = np.asarray(wi, float) / np.linalg.norm(wi)
    S = g * g * np.outer(f, f) + np.eye(3) - np.outer(f, f)
    six = np.array([S[0, 0], S[1, 1], S[2, 2], S[0, 1], S[0, 2], S[1, 2]], dtype=np.float32)
    phase = mi.load_dict({"type": "sggx", "S": {"type": "gridvolume", "grid": mi.VolumeGrid(six.reshape(1, 1, 1, 6)),
                                                "filter_type": "nearest"}})
    it = mi.MediumInteraction3f()
    it.wi = mi.Vector3f(*wi)
    it.sh_frame = mi.Frame3f(it.wi)  # as Mitsuba's media set it: a frame around wi
    it.p = mi.Point3f(0, 0, 0)
    ctx = mi.PhaseFunctionContext(None)
    rng = np.random.default_rng(seed)
    hist = np.zeros((nb_t, nb_p))
    weight = 0.0
    for _ in range(n):
        u = rng.random(3)
        wo, w, _pdf = phase.sample(ctx, it, float(u[0]), mi.Point2f(float(u[1]), float(u[2])))
        weight += float(w[0])
        ct = min(1.0, max(-1.0, wo.z))
        ph = np.arctan2(wo.y, wo.x) % (2 * np.pi)
        hist[min(nb_t - 1, int((ct + 1) / 2 * nb_t)), min(nb_p - 1, int(ph / (2 * np.pi) * nb_p))] += 1
    expected = np.zeros_like(hist)
    for a in range(nb_t):
        for b in range(nb_p):
            s = 0.0
            for q in range(3):
                for r in range(3):
                    ct = -1 + 2 * (a + (q + 0.5) / 3) / nb_t
                    ph = 2 * np.pi * (b + (r + 0.5) / 3) / nb_p
                    st = np.sqrt(max(0.0, 1 - ct * ct))
                    v = phase.eval_pdf(ctx, it, mi.Vector3f(st * np.cos(ph), st * np.sin(ph), ct))[0]
                    s += float(v[0]) if hasattr(v, "__len__") else float(v)
            expected[a, b] = s / 9 * (2 / nb_t) * (2 * np.pi / nb_p) * n
    mask = expected > 5
    chi2 = float(((hist[mask] - expected[mask]) ** 2 / expected[mask]).sum())
    return expected.sum() / n, chi2, int(mask.sum()) - 1, weight / n


print("f, wi, integral of eval, chi2, dof, mean sample weight")
for f, wi in [((0, 0, 1), (0, 0, 1)), ((1, 0, 0), (0, 0, 1)), ((0.3, 0.5, 0.81), (0, 0, 1)), ((0, 0, 1), (1, 0, 0)),
              ((0.3, 0.5, 0.81), (1, 0, 0)), ((0, 0, 1), (0.2, -0.6, 0.7)), ((0.3, 0.5, 0.81), (0.2, -0.6, 0.7))]:
    integral, chi2, dof, w = check(f, wi)
    print(f"{f}, {wi}, {integral:.4f}, {chi2:.0f}, {dof}, {w:.3f}")
