// Fuzz target (b): sampling plan validation (proto/plan.h), a plan in protobuf text format as a
// client sends it. Properties beyond "no crash, leak or sanitizer report": a plan that passes
// ValidatePlan (after WithDefaults) has at most the limit's directions, IncidentDirections gives
// exactly theta x phi of them inside [0, 90) x [-360, 360], its wavelength bins are that many
// ordered, non-empty, finite bins (the tracer divides by their wavelengths and wavenumber
// widths), and a tighter limit never accepts what the default refuses. A refusal is
// INVALID_ARGUMENT naming a "plan." field.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_check.h"
#include "gonio/proto/plan.h"
#include "google/protobuf/io/tokenizer.h"
#include "google/protobuf/text_format.h"

namespace {
// Syntax errors are the common case here; protobuf would log each one.
class Quiet : public google::protobuf::io::ErrorCollector {
 public:
  void AddError(int, int, const std::string&) override {}
};
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace gonio;
  proto::SamplingPlan in;
  google::protobuf::TextFormat::Parser parser;
  Quiet quiet;
  parser.RecordErrorsTo(&quiet);
  if (!parser.ParseFromString(std::string(reinterpret_cast<const char*>(data), size), &in)) {
    return 0;
  }
  const proto::SamplingPlan plan = proto::WithDefaults(in);
  std::string text;
  google::protobuf::TextFormat::PrintToString(plan, &text);

  proto::PlanLimits tight;
  tight.max_directions = 4;
  tight.max_rays = 1000;
  const absl::Status tight_status = proto::ValidatePlan(plan, tight);
  const absl::Status s = proto::ValidatePlan(plan);
  for (const absl::Status& st : {s, tight_status}) {
    GONIO_FUZZ_CHECK(st.ok() || (st.code() == absl::StatusCode::kInvalidArgument &&
                                 st.message().rfind("plan.", 0) == 0),
                     st.ToString());
  }
  GONIO_FUZZ_CHECK(!tight_status.ok() || s.ok(),
                   "tight limits accept, defaults refuse: " + s.ToString() + "\n" + text);
  if (!s.ok()) return 0;

  const std::vector<proto::Direction> dirs = proto::IncidentDirections(plan);
  const int64_t want = int64_t(plan.theta_deg_size()) * std::max(1, plan.phi_deg_size());
  GONIO_FUZZ_CHECK(int64_t(dirs.size()) == want && want >= 1 && want <= proto::kMaxDirections,
                   text);
  for (const proto::Direction& d : dirs) {
    GONIO_FUZZ_CHECK(d.theta_deg() >= 0 && d.theta_deg() < 90, text);
    GONIO_FUZZ_CHECK(d.phi_deg() >= -360 && d.phi_deg() <= 360, text);
  }
  GONIO_FUZZ_CHECK(plan.rays() >= 1 && plan.rays() <= proto::kMaxRays, text);
  const std::vector<proto::WavelengthBin> bins = proto::WavelengthBins(plan);
  GONIO_FUZZ_CHECK(bins.size() == plan.wavelengths() && !bins.empty(), text);
  for (size_t b = 0; b < bins.size(); ++b) {
    const proto::WavelengthBin& w = bins[b];
    GONIO_FUZZ_CHECK(w.lo_nm > 0 && w.lo_nm < w.center_nm && w.center_nm < w.hi_nm,
                     "bin " + std::to_string(b) + " is empty or out of order:\n" + text);
    GONIO_FUZZ_CHECK(b == 0 || bins[b - 1].center_nm < w.center_nm, text);
    GONIO_FUZZ_CHECK(
        std::isfinite(w.sigma_center()) && std::isfinite(w.sigma_width()) && w.sigma_width() > 0,
        "bin " + std::to_string(b) + " has no finite wavenumber width:\n" + text);
  }
  return 0;
}
