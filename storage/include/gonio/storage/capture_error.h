// A capture's own Monte Carlo error (issue 31 item 2, the measure `--target-error` is to stop
// on): from one incident direction's records and their variances (storage/capture_tree.cpp:
// each record's variance treats the incident rays as independent trials), with no reference.
#ifndef GONIO_STORAGE_CAPTURE_ERROR_H_
#define GONIO_STORAGE_CAPTURE_ERROR_H_

#include <vector>

#include "gonio/capture.pb.h"
#include "google/protobuf/repeated_ptr_field.h"

namespace gonio::storage {

struct CaptureError {
  // Per bin: the relative standard error of the albedo (reflected plus transmitted, the sum of
  // the records' ratios), sqrt(sum of their variances) / sum of their ratios -- records taken as
  // independent, as the albedo's error bars are elsewhere; 0 where the bin has no light.
  std::vector<double> albedo;
  // The largest of those over the bins that hold at least kErrorBinShare of the brightest bin's
  // albedo (a black bin's relative error means nothing).
  double albedo_worst = 0.0;
  // The records that carry half the flux (bin-averaged ratios, largest first, until they hold
  // half the total): the RMS over them, weighted by their flux, of each one's relative standard
  // error, sqrt(mean_b variance_b) / mean_b ratio_b.
  double records = 0.0;
  // The noise of the BRDF's point values over the hemisphere (issue 31: what a relative RMS over
  // directions measures), per side holding at least kErrorBinShare of the albedo: per bin,
  // sqrt(2 pi sum_c variance_c / omega_c) / sum_c ratio_c (omega_c the cell's solid angle: the
  // cells' flux densities read by directions spread evenly over a hemisphere), the RMS over the
  // bins holding kErrorBinShare of the side's brightest; the larger side's.
  double points = 0.0;
  // What --target-error stops on: the albedo's worst bin or the point values, the larger.
  double worst() const { return albedo_worst > points ? albedo_worst : points; }
};
inline constexpr double kErrorBinShare = 0.01;

// The error of the records of one incident direction, each with `bins` ratios and variances
// (records with fewer are read as far as they go).
CaptureError EstimateCaptureError(
    const google::protobuf::RepeatedPtrField<proto::CellRecord>& records, int bins);

}  // namespace gonio::storage

#endif  // GONIO_STORAGE_CAPTURE_ERROR_H_
