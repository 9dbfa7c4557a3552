// Bindings of the Gaussian process: GridGp (incremental posterior over one grid), the log
// marginal likelihood with its gradient, and hyperparameter fitting. Python wrappers
// with documentation live in python/deepig/gp.py.
#include <pybind11/stl.h>

#include <cmath>
#include <stdexcept>
#include <string>

#include "bindings/bindings.h"
#include "deepig/gp/grid_gp.h"
#include "deepig/gp/likelihood.h"

namespace deepig::bindings {

namespace {

using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

py::array VectorAsGrid(const std::vector<double>& v, int rows, int cols) {
  py::array_t<double> a({rows, cols});
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

py::array Gradient3(const gp::Gradient& g) {
  py::array_t<double> a(3);
  for (int k = 0; k < 3; ++k) a.mutable_data()[k] = g[k];
  return a;
}

int CellIndex(const gp::GridGp& gp, const py::handle& cell) {
  if (py::isinstance<py::int_>(cell) && !py::isinstance<py::bool_>(cell)) {
    const long v = cell.cast<long>();
    if (v < 0 || v >= gp.num_cells()) {
      throw py::value_error("cell " + std::to_string(v) + " is off the grid (" +
                            std::to_string(gp.num_cells()) + " cells)");
    }
    return static_cast<int>(v);
  }
  if (py::isinstance<py::sequence>(cell) && py::len(cell) == 2) {
    const auto seq = py::reinterpret_borrow<py::sequence>(cell);
    const long r = py::int_(seq[0]).cast<long>(), c = py::int_(seq[1]).cast<long>();
    if (r < 0 || r >= gp.rows() || c < 0 || c >= gp.cols()) {
      throw py::value_error("cell (" + std::to_string(r) + ", " + std::to_string(c) +
                            ") is off the " + std::to_string(gp.rows()) + "x" +
                            std::to_string(gp.cols()) + " grid");
    }
    return static_cast<int>(r * gp.cols() + c);
  }
  throw py::type_error("cell must be a row-major index or a (row, col) pair");
}

void Bounds(const py::object& b, const char* name, double* lo, double* hi) {
  if (b.is_none()) return;
  const auto t = b.cast<std::pair<double, double>>();
  if (!(t.first > 0.0 && t.second > t.first && std::isfinite(t.second))) {
    throw py::value_error(std::string(name) + " bounds must be 0 < low < high, finite");
  }
  *lo = t.first;
  *hi = t.second;
}

}  // namespace

void InitGp(py::module_& mod) {
  py::class_<gp::GridGp>(mod, "GridGp",
                         "Zero-mean SE-kernel GP over one grid, conditioned incrementally.")
      .def(py::init([](int rows, int cols, double lengthscale, double sigma_f, double sigma_n,
                       int capacity) {
             return gp::GridGp(rows, cols, gp::Hyper{lengthscale, sigma_f, sigma_n}, capacity);
           }),
           py::arg("rows"), py::arg("cols"), py::arg("lengthscale"), py::arg("sigma_f"),
           py::arg("sigma_n"), py::arg("capacity") = 0)
      .def("reset", &gp::GridGp::Reset)
      .def(
          "add",
          [](gp::GridGp& g, const py::handle& cell, double z) { g.Add(CellIndex(g, cell), z); },
          py::arg("cell"), py::arg("z"))
      .def_property_readonly("rows", &gp::GridGp::rows)
      .def_property_readonly("cols", &gp::GridGp::cols)
      .def_property_readonly("num_measurements", &gp::GridGp::num_measurements)
      .def_property_readonly("lengthscale",
                             [](const gp::GridGp& g) { return g.hyper().lengthscale; })
      .def_property_readonly("sigma_f", [](const gp::GridGp& g) { return g.hyper().sigma_f; })
      .def_property_readonly("sigma_n", [](const gp::GridGp& g) { return g.hyper().sigma_n; })
      .def_property_readonly("cells",
                             [](const gp::GridGp& g) {
                               py::array_t<int32_t> a(static_cast<py::ssize_t>(g.cells().size()));
                               std::copy(g.cells().begin(), g.cells().end(), a.mutable_data());
                               return a;
                             })
      .def_property_readonly("values",
                             [](const gp::GridGp& g) {
                               py::array_t<double> a(static_cast<py::ssize_t>(g.values().size()));
                               std::copy(g.values().begin(), g.values().end(), a.mutable_data());
                               return a;
                             })
      .def_property_readonly(
          "mean", [](const gp::GridGp& g) { return VectorAsGrid(g.mean(), g.rows(), g.cols()); })
      .def_property_readonly(
          "variance",
          [](const gp::GridGp& g) { return VectorAsGrid(g.variance(), g.rows(), g.cols()); })
      .def(
          "covariance",
          [](const gp::GridGp& g, const py::handle& a, const py::handle& b) {
            return g.Covariance(CellIndex(g, a), CellIndex(g, b));
          },
          py::arg("a"), py::arg("b"))
      .def(
          "covariance_row",
          [](const gp::GridGp& g, const py::handle& a) {
            std::vector<double> out(static_cast<size_t>(g.num_cells()));
            g.CovarianceRow(CellIndex(g, a), out.data());
            return VectorAsGrid(out, g.rows(), g.cols());
          },
          py::arg("cell"))
      .def(
          "mean_if_added",
          [](const gp::GridGp& g, const py::handle& cell, double z) {
            if (!std::isfinite(z)) throw py::value_error("z is NaN or inf");
            std::vector<double> out(static_cast<size_t>(g.num_cells()));
            g.MeanIfAdded(CellIndex(g, cell), z, out.data());
            return VectorAsGrid(out, g.rows(), g.cols());
          },
          py::arg("cell"), py::arg("z"))
      .def("entropy", &gp::GridGp::Entropy)
      .def("mutual_information", &gp::GridGp::MutualInformation)
      .def("log_marginal_likelihood", &gp::GridGp::LogMarginalLikelihood)
      .def("cholesky", [](const gp::GridGp& g) {
        const Eigen::MatrixXd l = g.Cholesky();
        py::array_t<double> a({l.rows(), l.cols()});
        for (Eigen::Index i = 0; i < l.rows(); ++i) {
          for (Eigen::Index j = 0; j < l.cols(); ++j) a.mutable_at(i, j) = l(i, j);
        }
        return a;
      });

  mod.def(
      "gp_log_marginal_likelihood",
      [](const DoubleArray& points, const DoubleArray& values, double lengthscale, double sigma_f,
         double sigma_n) {
        if (points.ndim() != 2 || points.shape(1) != 2) {
          throw py::value_error("points must have shape (m, 2)");
        }
        if (values.ndim() != 1 || values.shape(0) != points.shape(0)) {
          throw py::value_error("values must have shape (m,) with m = len(points)");
        }
        using RowMat2 = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;
        const Eigen::MatrixXd x = Eigen::Map<const RowMat2>(points.data(), points.shape(0), 2);
        const Eigen::VectorXd y = Eigen::Map<const Eigen::VectorXd>(values.data(), values.shape(0));
        gp::Gradient g;
        const double lml =
            gp::LogMarginalLikelihood(x, y, gp::Hyper{lengthscale, sigma_f, sigma_n}, &g);
        return py::make_tuple(lml, Gradient3(g));
      },
      py::arg("points"), py::arg("values"), py::arg("lengthscale"), py::arg("sigma_f"),
      py::arg("sigma_n"),
      "Dense LML of values at points (m, 2) and its gradient w.r.t. log hyperparameters.");

  mod.def(
      "gp_grid_log_marginal_likelihood",
      [](const py::object& fields, double lengthscale, double sigma_f, double sigma_n) {
        const gp::GridLikelihood lik(RastersFrom(fields, "fields"));
        gp::Gradient g;
        const double lml = lik.Evaluate(gp::Hyper{lengthscale, sigma_f, sigma_n}, &g);
        return py::make_tuple(lml, Gradient3(g));
      },
      py::arg("fields"), py::arg("lengthscale"), py::arg("sigma_f"), py::arg("sigma_n"),
      "Summed LML of fully observed fields (Kronecker fast path) and its gradient.");

  mod.def(
      "gp_fit",
      [](const py::object& fields, const py::object& lengthscale_bounds,
         const py::object& sigma_f_bounds, const py::object& sigma_n_bounds, int max_iterations,
         double tolerance) {
        const std::vector<Grid> f = RastersFrom(fields, "fields");
        gp::FitOptions o;
        Bounds(lengthscale_bounds, "lengthscale", &o.lengthscale_min, &o.lengthscale_max);
        Bounds(sigma_f_bounds, "sigma_f", &o.sigma_f_min, &o.sigma_f_max);
        Bounds(sigma_n_bounds, "sigma_n", &o.sigma_n_min, &o.sigma_n_max);
        o.max_iterations = max_iterations;
        o.tolerance = tolerance;
        gp::FitResult r;
        {
          py::gil_scoped_release release;
          r = gp::Fit(f, o);
        }
        py::dict d;
        d["lengthscale"] = r.hyper.lengthscale;
        d["sigma_f"] = r.hyper.sigma_f;
        d["sigma_n"] = r.hyper.sigma_n;
        d["log_likelihood"] = r.log_likelihood;
        d["iterations"] = r.iterations;
        d["evaluations"] = r.evaluations;
        d["converged"] = r.converged;
        d["start_log_likelihoods"] = r.start_log_likelihoods;
        return d;
      },
      py::arg("fields"), py::arg("lengthscale_bounds") = py::none(),
      py::arg("sigma_f_bounds") = py::none(), py::arg("sigma_n_bounds") = py::none(),
      py::arg("max_iterations") = 200, py::arg("tolerance") = 1e-9,
      "Maximises the summed LML over fully observed fields; returns a dict.");
}

}  // namespace deepig::bindings
