// Backend selection from a camera spec "BACKEND:ARGUMENT". Each backend lives
// in its own folder; a backend that is not built here is named in the error.
#include "hal/camera.h"

#include <array>

#include "hal/replay/replay_camera.h"
#if GAZED_WITH_V4L2
#include "hal/v4l2/v4l2_camera.h"
#endif
#if GAZED_WITH_LIBCAMERA
#include "hal/libcamera/libcamera_camera.h"
#include "hal/libcamera/libcamera_process_camera.h"
#endif

namespace gazed::hal {

namespace {

// The backends this build has, in the order they are listed in errors.
constexpr std::string_view kBackends[] = {
	"replay",
#if GAZED_WITH_V4L2
	"v4l2",
#endif
#if GAZED_WITH_LIBCAMERA
	"libcamera",
#endif
};

std::string backend_list()
{
	std::string list;
	for (std::string_view backend : kBackends) {
		if (!list.empty())
			list += ", ";
		list += std::string(backend) + ":";
	}
	return list;
}

} // namespace

const char *pixel_format_name(PixelFormat format)
{
	switch (format) {
	case PixelFormat::Gray8:
		return "Gray8";
	case PixelFormat::YUYV:
		return "YUYV";
	case PixelFormat::NV12:
		return "NV12";
	case PixelFormat::MJPEG:
		return "MJPEG";
	case PixelFormat::BGR24:
		return "BGR24";
	}
	return "unknown";
}

std::unique_ptr<Camera> create_camera(std::string_view spec, std::string &error)
{
	const std::size_t colon = spec.find(':');
	if (colon == std::string_view::npos || colon == 0) {
		error = "camera spec '" + std::string(spec) +
			"' names no backend; expected BACKEND:ARGUMENT, this build has " +
			backend_list();
		return nullptr;
	}
	const std::string_view backend = spec.substr(0, colon);
	const std::string_view argument = spec.substr(colon + 1);

	if (backend == "replay") {
		if (argument.empty()) {
			error = "camera spec '" + std::string(spec) +
				"': replay needs a path (replay:PATH to a video, image, image "
				"folder, glob or gazed recording)";
			return nullptr;
		}
		return std::make_unique<ReplayCamera>(std::string(argument));
	}
#if GAZED_WITH_V4L2
	if (backend == "v4l2") {
		V4l2Options options;
		if (!parse_v4l2_argument(argument, options, error))
			return nullptr;
		return std::make_unique<V4l2Camera>(std::move(options));
	}
#endif
#if GAZED_WITH_LIBCAMERA
	if (backend == "libcamera") {
		LibcameraOptions options;
		if (!parse_libcamera_argument(argument, options, error))
			return nullptr;
		// libcamera itself runs in a helper process: see
		// libcamera_process_camera.h for why.
		return std::make_unique<LibcameraProcessCamera>(std::string(argument));
	}
#endif

	error = "camera spec '" + std::string(spec) + "': backend '" + std::string(backend) +
		"' is unknown or not built; this build has " + backend_list();
	return nullptr;
}

} // namespace gazed::hal
