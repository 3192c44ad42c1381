// Turns a person detector's raw net outputs into scored person boxes. Each detector family has its
// own output layout, named by its sidecar's "output.kind"; PersonDetector looks the kind up in a
// registry of decoders, so adding a detector is one decoder file (src/core/perception/detector_decoders/) that
// registers itself with URGR_REGISTER_DETECTOR_DECODER, and a sidecar naming its kind.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "urgr/models/model_sidecar.hpp"

namespace urgr {

/// How the image passed to the detector became the net input: stretched (the sidecar's
/// "input.resize") from `image` to `net_input` pixels.
struct DetectorInputGeometry {
  cv::Size net_input;
  cv::Size image;
  double imagePixelsPerNetPixelX() const { return static_cast<double>(image.width) / net_input.width; }
  double imagePixelsPerNetPixelY() const { return static_cast<double>(image.height) / net_input.height; }
};

/// One decoded person box, in net-input pixels (before non-maximum suppression).
struct DetectorCandidate {
  cv::Rect2d box;
  float score = 0;  // person confidence, 0..1
};

class DetectorDecoder {
 public:
  virtual ~DetectorDecoder() = default;

  /// The graph outputs this decoder reads, in the order decode() receives them.
  virtual const std::vector<std::string>& outputNames() const = 0;

  /// Every person candidate scoring at least `score_threshold`, in net-input pixels. `outputs` holds
  /// one tensor per outputNames() entry. Throws urgr::Error when their shapes do not match the
  /// sidecar the decoder was made from.
  virtual std::vector<DetectorCandidate> decode(const std::vector<cv::Mat>& outputs,
                                                const DetectorInputGeometry& geometry,
                                                float score_threshold) const = 0;
};

/// Makes a decoder from a detector sidecar (reading its "output" block); throws urgr::Error naming
/// the sidecar and the bad field.
using DetectorDecoderFactory = std::function<std::unique_ptr<DetectorDecoder>(const ModelSidecar&)>;

/// Registers `factory` for sidecars whose "output.kind" is `kind`. Returns true, so that a decoder
/// file can register at static initialisation (URGR_REGISTER_DETECTOR_DECODER). Throws urgr::Error
/// when `kind` is empty or already registered.
bool registerDetectorDecoder(const std::string& kind, DetectorDecoderFactory factory);

/// The registered kinds, sorted.
std::vector<std::string> detectorDecoderKinds();

/// The decoder for `sidecar.output_kind`. Throws urgr::Error naming the sidecar, its kind and the
/// known kinds when no decoder is registered for it.
std::unique_ptr<DetectorDecoder> makeDetectorDecoder(const ModelSidecar& sidecar);

}  // namespace urgr

#define URGR_DETECTOR_DECODER_CONCAT_(a, b) a##b
#define URGR_DETECTOR_DECODER_NAME_(line) URGR_DETECTOR_DECODER_CONCAT_(urgr_detector_decoder_registered_, line)
/// Registers the DetectorDecoderFactory that follows `kind` under `kind` at static initialisation;
/// use at namespace scope in the decoder's own file.
#define URGR_REGISTER_DETECTOR_DECODER(kind, ...)                                          \
  namespace {                                                                             \
  [[maybe_unused]] const bool URGR_DETECTOR_DECODER_NAME_(__LINE__) =                     \
      ::urgr::registerDetectorDecoder(kind, __VA_ARGS__);                                 \
  }
