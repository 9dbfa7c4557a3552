"""deepig.gp against scikit-learn, finite differences, and known hyperparameters."""

import deepig.config
import numpy as np
import pytest
from deepig import gp

sklearn = pytest.importorskip("sklearn")
from sklearn.gaussian_process import GaussianProcessRegressor  # noqa: E402
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel  # noqa: E402

TOL = 1e-6


def _sklearn_gp(x, y, lengthscale, sigma_f, sigma_n):
    # Free (not "fixed") hyperparameters so that sklearn's theta and gradient cover all
    # three; optimizer=None keeps them where they are.
    kernel = ConstantKernel(sigma_f**2) * RBF(lengthscale) + WhiteKernel(sigma_n**2)
    return GaussianProcessRegressor(kernel, alpha=0.0, optimizer=None).fit(x, y)


def _grid_points(rows, cols):
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    return np.stack([r.ravel(), c.ravel()], axis=1).astype(float)


@pytest.mark.parametrize(
    "rows, cols, hyper, m",
    [(10, 10, (2.0, 1.5, 0.3), 40), (7, 12, (1.2, 0.7, 0.05), 60), (32, 32, (3.0, 2.0, 0.5), 80)],
)
def test_posterior_and_lml_equal_sklearn(rows, cols, hyper, m):
    rng = np.random.default_rng(rows * cols)
    cells = rng.integers(0, rows * cols, size=m)
    cells[m // 2 :: 5] = cells[0]  # repeated measurements of one cell
    z = rng.normal(1.0, 2.0, size=m)
    model = gp.GP(rows, cols, *hyper)
    model.add_many(cells, z)
    pts = _grid_points(rows, cols)
    ref = _sklearn_gp(pts[cells], z, *hyper)
    mean, std = ref.predict(pts, return_std=True)
    sn2 = hyper[2] ** 2
    # sklearn's WhiteKernel adds sigma_n^2 to the predicted variance at every test point
    # (kernel.diag); ours is the latent field's variance, so compare like with like.
    np.testing.assert_allclose(model.mean.ravel(), mean, atol=TOL, rtol=0)
    np.testing.assert_allclose(model.variance.ravel(), std**2 - sn2, atol=TOL, rtol=0)
    assert model.log_marginal_likelihood() == pytest.approx(
        ref.log_marginal_likelihood_value_, abs=TOL
    )
    dense, grad = gp.log_marginal_likelihood(pts[cells], z, *hyper)
    assert dense == pytest.approx(ref.log_marginal_likelihood_value_, abs=TOL)
    # sklearn's gradient is w.r.t. log(sf^2), log l, log(sn^2); ours w.r.t. log l, log sf,
    # log sn.
    theta = ref.kernel_.theta
    _, sk_grad = ref.log_marginal_likelihood(theta, eval_gradient=True, clone_kernel=False)
    np.testing.assert_allclose(grad, [sk_grad[1], 2 * sk_grad[0], 2 * sk_grad[2]], atol=1e-6)


def test_incremental_matches_sklearn_after_every_add():
    rows, cols, hyper = 6, 8, (1.7, 1.1, 0.2)
    rng = np.random.default_rng(4)
    cells = rng.integers(0, rows * cols, size=25)
    z = rng.normal(size=25)
    model = gp.GP(rows, cols, *hyper, capacity=1)
    pts = _grid_points(rows, cols)
    for i in range(25):
        model.add(int(cells[i]), z[i])
        ref = _sklearn_gp(pts[cells[: i + 1]], z[: i + 1], *hyper)
        mean, std = ref.predict(pts, return_std=True)
        np.testing.assert_allclose(model.mean.ravel(), mean, atol=TOL, rtol=0)
        np.testing.assert_allclose(model.variance.ravel(), std**2 - hyper[2] ** 2, atol=TOL)
    assert model.num_measurements == 25
    np.testing.assert_array_equal(model.cells, cells)
    np.testing.assert_array_equal(model.values, z)


def test_cholesky_entropy_mutual_information_and_what_if():
    rows, cols, (ls, sf, sn) = 5, 6, (1.5, 1.3, 0.25)
    model = gp.GP(rows, cols, ls, sf, sn)
    cells = [(0, 0), (2, 3), (2, 3), (4, 5), 7]
    model.add_many(cells, [0.5, -1.0, -0.8, 2.0, 0.1])
    pts = _grid_points(rows, cols)
    idx = [0, 15, 15, 29, 7]
    d2 = ((pts[idx][:, None] - pts[idx][None]) ** 2).sum(-1)
    kaa = sf**2 * np.exp(-d2 / (2 * ls * ls))
    lo = model.cholesky()
    np.testing.assert_allclose(lo @ lo.T, kaa + sn**2 * np.eye(5), atol=1e-12)
    mi = 0.5 * np.linalg.slogdet(np.eye(5) + kaa / sn**2)[1]
    assert model.mutual_information() == pytest.approx(mi, abs=1e-10)
    entropy = 0.5 * np.sum(np.log(2 * np.pi * np.e * model.variance))
    assert model.entropy() == pytest.approx(entropy, abs=1e-10)
    what_if = model.mean_if_added((1, 1), 3.0)
    np.testing.assert_allclose(model.covariance_row(8).ravel()[8], model.variance.ravel()[8])
    assert model.covariance(8, 3) == pytest.approx(model.covariance_row(8).ravel()[3])
    model.add((1, 1), 3.0)
    np.testing.assert_allclose(what_if, model.mean, atol=1e-12)
    model.reset()
    assert model.num_measurements == 0
    np.testing.assert_array_equal(model.mean, 0.0)
    np.testing.assert_allclose(model.variance, sf**2)
    assert model.hyperparameters == gp.Hyperparameters(ls, sf, sn)


def test_repeated_measurements_count_separately():
    twice = gp.GP(4, 4, 1.5, 1.0, 0.4)
    twice.add(5, 1.0)
    twice.add(5, 2.0)
    once = gp.GP(4, 4, 1.5, 1.0, 0.4 / np.sqrt(2))
    once.add(5, 1.5)
    np.testing.assert_allclose(twice.mean, once.mean, atol=1e-12)
    np.testing.assert_allclose(twice.variance, once.variance, atol=1e-12)


@pytest.mark.parametrize("which", ["dense", "grid"])
def test_gradient_matches_finite_differences(which):
    rng = np.random.default_rng(2)
    hyper = np.array([1.8, 0.9, 0.3])
    if which == "dense":
        pts = rng.integers(0, 8, size=(30, 2)).astype(float)
        y = rng.normal(size=30)

        def f(h):
            return gp.log_marginal_likelihood(pts, y, *h)
    else:
        fields = rng.normal(size=(3, 6, 5))

        def f(h):
            return gp.grid_log_marginal_likelihood(fields, *h)

    _, grad = f(hyper)
    eps = 1e-6
    for k in range(3):
        up, down = hyper.copy(), hyper.copy()
        up[k] *= np.exp(eps)
        down[k] *= np.exp(-eps)
        fd = (f(up)[0] - f(down)[0]) / (2 * eps)
        assert grad[k] == pytest.approx(fd, rel=1e-6, abs=1e-6), k


def test_grid_likelihood_equals_dense_sum():
    rng = np.random.default_rng(9)
    fields = rng.normal(size=(4, 5, 7))
    pts = _grid_points(5, 7)
    total, grad = gp.grid_log_marginal_likelihood(fields, 2.2, 1.1, 0.4)
    dense = [gp.log_marginal_likelihood(pts, f.ravel(), 2.2, 1.1, 0.4) for f in fields]
    assert total == pytest.approx(sum(d[0] for d in dense), abs=1e-8)
    np.testing.assert_allclose(grad, sum(d[1] for d in dense), atol=1e-8)


def _sample(rows, cols, hyper, count, seed):
    ls, sf, sn = hyper
    pts = _grid_points(rows, cols)
    d2 = ((pts[:, None] - pts[None]) ** 2).sum(-1)
    k = sf**2 * np.exp(-d2 / (2 * ls * ls)) + sn**2 * np.eye(rows * cols)
    chol = np.linalg.cholesky(k)
    rng = np.random.default_rng(seed)
    return (chol @ rng.normal(size=(rows * cols, count))).T.reshape(count, rows, cols)


@pytest.mark.parametrize("truth", [(2.0, 1.5, 0.1), (1.0, 0.5, 0.2), (3.5, 2.0, 0.05)])
def test_fit_recovers_known_hyperparameters(truth):
    fields = _sample(12, 12, truth, 30, seed=int(truth[0] * 10))
    hyper, info = gp.fit(fields, full_output=True)
    assert info["converged"]
    assert hyper.lengthscale == pytest.approx(truth[0], rel=0.1)
    assert hyper.sigma_f == pytest.approx(truth[1], rel=0.2)
    assert hyper.sigma_n == pytest.approx(truth[2], rel=0.1)
    # A maximum: no better than the truth is impossible.
    lml_truth, _ = gp.grid_log_marginal_likelihood(fields, *truth)
    assert info["log_likelihood"] >= lml_truth - 1e-6
    # A list of 2-D arrays is the same input.
    assert gp.fit(list(fields)) == pytest.approx(hyper, rel=1e-9)


def test_fit_rejects_degenerate_input():
    ok = np.zeros((4, 4))
    ok[1, 2] = 1.0
    with pytest.raises(ValueError, match="at least one field"):
        gp.fit([])
    with pytest.raises(ValueError, match="at least one field"):
        gp.fit(np.zeros((0, 4, 4)))
    with pytest.raises(ValueError, match="field 1 is constant"):
        gp.fit([ok, np.full((4, 4), 2.0)])
    bad = ok.copy()
    bad[0, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        gp.fit([bad])
    bad[0, 0] = np.inf
    with pytest.raises(ValueError, match="NaN or inf"):
        gp.fit(bad)
    with pytest.raises(ValueError, match="4x5"):
        gp.fit([ok, np.zeros((4, 5))])
    with pytest.raises(ValueError, match="bounds"):
        gp.fit([ok], lengthscale_bounds=(3.0, 1.0))
    with pytest.raises(TypeError):
        gp.fit("fields")


def test_bounds_are_respected():
    fields = _sample(8, 8, (2.0, 1.0, 0.1), 5, seed=1)
    hyper = gp.fit(fields, sigma_n_bounds=(0.3, 1.0), lengthscale_bounds=(0.5, 1.5))
    assert 0.3 <= hyper.sigma_n <= 1.0
    assert 0.5 <= hyper.lengthscale <= 1.5


def test_bad_gp_input():
    with pytest.raises(ValueError, match="sigma_n"):
        gp.GP(3, 3, 1.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="lengthscale"):
        gp.GP(3, 3, -1.0, 1.0, 0.1)
    model = gp.GP(3, 3, 1.0, 1.0, 0.1)
    with pytest.raises(ValueError, match="cell 9 is off the 3x3 grid"):
        model.add(9, 1.0)
    with pytest.raises(ValueError, match="off the"):
        model.add((3, 0), 1.0)
    with pytest.raises(ValueError, match="z must be finite"):
        model.add(0, float("nan"))
    with pytest.raises(TypeError):
        model.add("a", 1.0)
    assert model.num_measurements == 0


def test_fit_task_on_generated_fields():
    fields = deepig.config.sample_fields(6, seed=123, generator="gaussian")
    assert fields.shape == (6, 10, 10)
    again = deepig.config.sample_fields(6, seed=123, generator="gaussian")
    np.testing.assert_array_equal(fields, again)
    hyper = deepig.config.fit_task(6, seed=123, generator="gaussian")
    assert hyper == pytest.approx(gp.fit(fields))
    assert 0.1 <= hyper.lengthscale <= 40 and hyper.sigma_f > 0 and hyper.sigma_n > 0
