// Bindings of the human-facing renderer and the video writer.
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "bindings/bindings.h"
#include "deepig/render/human_renderer.h"

namespace deepig::bindings {

namespace {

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
      [](const World& world, int cell_px, bool show_nrmse) {
        if (cell_px < 4 || cell_px > 256) throw py::value_error("cell_px must be in [4, 256]");
        if (!world.started()) throw py::value_error("render called before reset()");
        HumanRenderOptions options;
        options.cell_px = cell_px;
        options.show_nrmse = show_nrmse;
        // The GIL stays held so that no other Python thread steps the world mid-drawing.
        return BgrToRgbArray(HumanRenderer(options).Render(world));
      },
      py::arg("world"), py::arg("cell_px") = 32, py::arg("show_nrmse") = true,
      "Draws ground truth, estimate, robots with trails and the NRMSE curve: (H, W, 3) uint8 RGB.");
  mod.def("render_rgb",
          BadArguments("render_rgb(world, cell_px=32, show_nrmse=True): world a deepig.World "
                       "after reset(), cell_px an int in [4, 256], show_nrmse a bool"));
  mod.def(
      "write_video",
      [](const std::string& path, const py::list& frames, double fps) {
        if (!(fps > 0 && fps <= 1000)) throw py::value_error("fps must be in (0, 1000]");
        std::vector<cv::Mat> mats;
        for (size_t i = 0; i < frames.size(); ++i) {
          auto a =
              py::array_t<uint8_t, py::array::c_style | py::array::forcecast>::ensure(frames[i]);
          if (!a || a.ndim() != 3 || a.shape(2) != 3) {
            throw py::value_error("frames[" + std::to_string(i) +
                                  "] must be an (H, W, 3) uint8 array");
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
  mod.def("write_video",
          BadArguments("write_video(path, frames, fps=8.0): path a str, frames a list of "
                       "(H, W, 3) uint8 arrays, fps a number in (0, 1000]"));
}

}  // namespace deepig::bindings
