// Rounds of a target-error plan as tasks (issue 31 item 2): each direction's rounds are pieces,
// task rows of their own that any worker leases, so several workers share one direction's rays.
// A piece's exits wait in round_results; when a round's last piece lands its direction's pieces
// are joined in ray order (not arrival order) and the direction either gets its next round's
// pieces or its capture tree -- byte for byte what one worker::TraceTask of that many rays gives.
#include "absl/strings/str_cat.h"
#include "gonio/proto/plan.h"
#include "gonio/storage/brdf.h"
#include "gonio/storage/rounds.h"
#include "job_store.h"
#include "spdlog/spdlog.h"
#include "sqlite_db.h"
#include "status_macros.h"

namespace gonio::server {

std::string JobStore::CheckPiece(const JobSpec& spec, uint32_t direction, uint64_t first_ray,
                                 uint64_t end_ray, const proto::RoundPiece* piece) {
  if (piece == nullptr) {
    return absl::StrCat("result is a whole tree, the task is a piece of direction ", direction,
                        "'s rounds (rays ", first_ray, " to ", end_ray, ")");
  }
  if (piece->task_index() != direction || piece->first_ray() != first_ray ||
      piece->end_ray() != end_ray) {
    return absl::StrCat("piece is for task ", piece->task_index(), " rays [", piece->first_ray(),
                        ", ", piece->end_ray(), "), the lease is for task ", direction, " rays [",
                        first_ray, ", ", end_ray, ")");
  }
  const int bins = int(proto::WavelengthBins(spec.plan).size());
  absl::StatusOr<storage::ExitSamples> exits =
      storage::UnpackExits(piece->exits(), bins, first_ray, end_ray);
  if (!exits.ok()) return std::string(exits.status().message());
  for (const proto::EnergyBalance& e : piece->chunk_energy()) {
    if (e.reflected_size() != bins || e.transmitted_size() != bins || e.absorbed_size() != bins ||
        e.cut_off_size() != bins || e.lost_size() != bins) {
      return absl::StrCat("piece.chunk_energy: not ", bins, " bins");
    }
  }
  return "";
}

absl::Status JobStore::RoundPieceDoneLocked(const std::string& job_id, const JobSpec& spec,
                                            uint32_t direction, uint32_t round, int64_t now) {
  GONIO_ASSIGN_OR_RETURN(
      open, db_->Prepare("SELECT COUNT(*) FROM tasks WHERE job_id = ? AND direction = ? AND "
                         "round = ? AND state != 'DONE'"));
  open.Bind(1, job_id).Bind(2, int64_t(direction)).Bind(3, int64_t(round));
  GONIO_ASSIGN_OR_RETURN(orow, open.Step());
  if (!orow) return absl::InternalError("round count: no row");
  if (open.Int(0) > 0) return absl::OkStatus();  // pieces of this round still out

  // Every piece of rounds 0 .. round, in ray order: the merge does not depend on which worker
  // finished first.
  std::vector<proto::RoundPiece> pieces;
  GONIO_ASSIGN_OR_RETURN(
      q, db_->Prepare("SELECT result FROM round_results WHERE job_id = ? AND direction = ? "
                      "ORDER BY first_ray"));
  q.Bind(1, job_id).Bind(2, int64_t(direction));
  for (;;) {
    GONIO_ASSIGN_OR_RETURN(row, q.Step());
    if (!row) break;
    if (!pieces.emplace_back().ParseFromString(q.Blob(0))) {
      return FailJobLocked(job_id, absl::StrCat("task ", direction, ": stored piece unreadable"),
                           now);
    }
  }
  GONIO_ASSIGN_OR_RETURN(d, db_->Prepare("SELECT theta_deg, phi_deg FROM tasks WHERE job_id = ? "
                                         "AND idx = ?"));
  d.Bind(1, job_id).Bind(2, int64_t(direction));
  GONIO_ASSIGN_OR_RETURN(drow, d.Step());
  if (!drow)
    return absl::InternalError(absl::StrCat("task ", direction, " of ", job_id, " vanished"));
  proto::Direction incident;
  incident.set_theta_deg(d.Double(0));
  incident.set_phi_deg(d.Double(1));

  absl::StatusOr<storage::RoundMerge> merged =
      storage::MergeRoundPieces(spec.material, spec.plan, direction, incident, pieces);
  absl::Status checked =
      merged.ok() ? storage::CheckCaptureTree(spec.material, spec.plan, direction, merged->tree)
                  : merged.status();
  if (!checked.ok()) {
    return FailJobLocked(
        job_id,
        absl::StrCat("task ", direction, " (theta ", incident.theta_deg(), ", phi ",
                     incident.phi_deg(), "): round ", round, ": ", checked.message()),
        now);
  }
  spdlog::info("round done job={} task={} round={} rays={} error={:.4f} next_rays={}", job_id,
               direction, round, merged->tree.rays(), merged->error, merged->next_rays);
  if (merged->next_rays > 0) {
    const std::vector<storage::RayRange> next =
        storage::RoundPieces(spec.plan, merged->tree.rays(), merged->next_rays);
    GONIO_ASSIGN_OR_RETURN(m, db_->Prepare("SELECT MAX(idx) FROM tasks WHERE job_id = ?"));
    m.Bind(1, job_id);
    GONIO_ASSIGN_OR_RETURN(mrow, m.Step());
    if (!mrow) return absl::InternalError("max idx: no row");
    int64_t idx = m.Int(0);
    GONIO_ASSIGN_OR_RETURN(
        ins, db_->Prepare("INSERT INTO tasks (job_id, idx, theta_deg, phi_deg, state, direction, "
                          "round, first_ray, end_ray) VALUES (?, ?, ?, ?, 'QUEUED', ?, ?, ?, ?)"));
    for (const storage::RayRange& r : next) {
      ins.Reset();
      ins.Bind(1, job_id)
          .Bind(2, ++idx)
          .Bind(3, incident.theta_deg())
          .Bind(4, incident.phi_deg())
          .Bind(5, int64_t(direction))
          .Bind(6, int64_t(round + 1))
          .Bind(7, int64_t(r.first_ray))
          .Bind(8, int64_t(r.end_ray));
      GONIO_RETURN_IF_ERROR(ins.Run());
    }
    GONIO_ASSIGN_OR_RETURN(
        j, db_->Prepare("UPDATE jobs SET tasks_total = tasks_total + ? WHERE id = ?"));
    j.Bind(1, int64_t(next.size())).Bind(2, job_id);
    return j.Run();
  }
  GONIO_ASSIGN_OR_RETURN(
      r,
      db_->Prepare("INSERT OR REPLACE INTO task_results (job_id, idx, result) VALUES (?, ?, ?)"));
  r.Bind(1, job_id).Bind(2, int64_t(direction)).BindBlob(3, merged->tree.SerializeAsString());
  GONIO_RETURN_IF_ERROR(r.Run());
  GONIO_ASSIGN_OR_RETURN(
      del, db_->Prepare("DELETE FROM round_results WHERE job_id = ? AND direction = ?"));
  del.Bind(1, job_id).Bind(2, int64_t(direction));
  return del.Run();
}

}  // namespace gonio::server
