// A job's priority (SubmitRequest.priority, issue 13): higher leases first, FIFO within one.
#ifndef GONIO_PROTO_PRIORITY_H_
#define GONIO_PROTO_PRIORITY_H_

namespace gonio::proto {

inline constexpr int kMinJobPriority = -100;
inline constexpr int kMaxJobPriority = 100;

}  // namespace gonio::proto

#endif  // GONIO_PROTO_PRIORITY_H_
