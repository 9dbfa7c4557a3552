// Bindings of the human-facing renderer and the video writer.
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "bindings/bindings.h"
#include "deepig/render/human_renderer.h"

namespace deepig::bindings {

namespace {

// The largest frame side write_video accepts: OpenCV's codecs refuse larger frames, and
// a side this large already means a frame of 768 MiB.
constexpr py::ssize_t kMaxFrameSide = 16384;

py::array BgrToRgbArray(const cv::Mat& bgr) {
  py::array_t<uint8_t> out({bgr.rows, bgr.cols, 3});
  cv::Mat rgb(bgr.rows, bgr.cols, CV_8UC3, out.mutable_data());
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return std::move(out);
}

}  // namespace

void InitRender(py::module_& mod) {
  mod.def(
      "render_rgb",
      [](const py::object& world_in, const py::object& cell_px_in,
         const py::object& show_nrmse_in) {
        if (!py::isinstance<World>(world_in)) {
          throw py::type_error(
              "render_rgb: world must be a deepig.World, got " +
              py::str(py::type::handle_of(world_in).attr("__name__")).cast<std::string>());
        }
        const World& world = world_in.cast<const World&>();
        const int cell_px = static_cast<int>(IntArg(cell_px_in, "cell_px", 4, 256));
        const bool show_nrmse = BoolArg(show_nrmse_in, "show_nrmse");
        if (!world.started()) throw py::value_error("render called before reset()");
        HumanRenderOptions options;
        options.cell_px = cell_px;
        options.show_nrmse = show_nrmse;
        // The GIL stays held so that no other Python thread steps the world mid-drawing.
        return BgrToRgbArray(HumanRenderer(options).Render(world));
      },
      py::arg("world"), py::arg("cell_px") = 32, py::arg("show_nrmse") = true,
      "Draws ground truth, estimate, robots with trails and the NRMSE curve: (H, W, 3) uint8 RGB.");
  mod.def(
      "write_video",
      [](const py::object& path_in, const py::object& frames_in, const py::object& fps_in) {
        if (!py::isinstance<py::str>(path_in) &&
            !py::isinstance(path_in, py::module_::import("os").attr("PathLike"))) {
          throw py::type_error("write_video: path must be a str or a path");
        }
        const std::string path = py::str(path_in).cast<std::string>();
        if (!py::isinstance<py::list>(frames_in) && !py::isinstance<py::tuple>(frames_in)) {
          throw py::type_error("write_video: frames must be a list of (H, W, 3) uint8 arrays");
        }
        const py::sequence frames = py::reinterpret_borrow<py::sequence>(frames_in);
        const double fps = RealArg(fps_in, "fps", 1e-3, 1000.0);
        std::vector<cv::Mat> mats;
        for (size_t i = 0; i < frames.size(); ++i) {
          const py::object frame = frames[i];
          const std::string where = "frames[" + std::to_string(i) + "]";
          if (!py::isinstance<py::array_t<uint8_t>>(frame)) {
            throw py::value_error(
                where + " must be an (H, W, 3) uint8 array, got " +
                py::repr(frame.attr("__class__")).cast<std::string>() +
                (py::isinstance<py::array>(frame)
                     ? " of dtype " + py::str(frame.attr("dtype")).cast<std::string>()
                     : std::string()));
          }
          auto a = py::array_t<uint8_t, py::array::c_style | py::array::forcecast>::ensure(frame);
          if (!a || a.ndim() != 3 || a.shape(2) != 3) {
            throw py::value_error(where + " must be an (H, W, 3) uint8 array");
          }
          if (a.shape(0) < 1 || a.shape(1) < 1 || a.shape(0) > kMaxFrameSide ||
              a.shape(1) > kMaxFrameSide) {
            throw py::value_error(where + " is " + std::to_string(a.shape(0)) + " x " +
                                  std::to_string(a.shape(1)) + "; H and W must be in [1, " +
                                  std::to_string(kMaxFrameSide) + "]");
          }
          cv::Mat rgb(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)), CV_8UC3,
                      const_cast<uint8_t*>(a.data()));
          cv::Mat bgr;
          cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
          mats.push_back(bgr);
        }
        py::gil_scoped_release release;
        WriteVideo(path, mats, fps);
      },
      py::arg("path"), py::arg("frames"), py::arg("fps") = 8.0,
      "Writes RGB frames as a video (.avi: MJPG, .mp4: mp4v) with OpenCV.");
}

}  // namespace deepig::bindings
