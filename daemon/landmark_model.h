// Loading Debian's dlib 68-point landmark model into the project's flat
// representation. Runs once at start (and on a model change); allowed to
// allocate and to take a second or two.
#pragma once

#include <string>

#include "algo/shape_predictor.h"

namespace dlib {
class shape_predictor;
}

namespace gazed::daemon {

// Reads a serialized dlib::shape_predictor from path and flattens it. On
// failure returns false and sets error to a message naming the file and what
// was wrong (missing, unreadable, empty, truncated, not a shape predictor,
// unsupported tree shape).
bool load_dlib_landmark_model(const std::string &path, algo::ShapePredictorModel &out,
			      std::string &error);

// Flattens an already loaded dlib predictor; the tests use it to compare with
// the very object dlib runs.
bool flatten_shape_predictor(const dlib::shape_predictor &predictor,
			     algo::ShapePredictorModel &out, std::string &error);

} // namespace gazed::daemon
