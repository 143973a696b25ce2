// The MPI engine's collectives besides the ray-state exchange.
#include "mpi/detail/collectives.h"

#include <algorithm>
#include <cstring>

namespace vopt::engine::mpi::detail {

Status AgreeStatus(MPI_Comm comm, const Status& local) {
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  int first = local.ok() ? size : rank;
  MPI_Allreduce(MPI_IN_PLACE, &first, 1, MPI_INT, MPI_MIN, comm);
  if (first == size) return Status::Ok();
  int code = static_cast<int>(local.code());
  std::string message = local.message();
  int length = static_cast<int>(message.size());
  MPI_Bcast(&code, 1, MPI_INT, first, comm);
  MPI_Bcast(&length, 1, MPI_INT, first, comm);
  message.resize(length);
  MPI_Bcast(message.data(), length, MPI_CHAR, first, comm);
  return Status(static_cast<StatusCode>(code), "rank " + std::to_string(first) + ": " + message);
}

Status CheckSame(MPI_Comm comm, const std::string& what, const void* bytes, int size) {
  int rank = 0, ranks = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &ranks);
  std::vector<char> mine(static_cast<const char*>(bytes), static_cast<const char*>(bytes) + size);
  std::vector<char> root = mine;
  MPI_Bcast(root.data(), size, MPI_BYTE, 0, comm);
  int differs = mine != root ? rank : ranks;
  MPI_Allreduce(MPI_IN_PLACE, &differs, 1, MPI_INT, MPI_MIN, comm);
  if (differs == ranks) return Status::Ok();
  return InvalidArgument("ranks disagree on " + what + ": rank " + std::to_string(differs) +
                         " differs from rank 0");
}

namespace {

constexpr int kRecordBytes = 12;  // uint32 cell, uint64 count

}  // namespace

void AllreduceHistograms(MPI_Comm comm, std::vector<SparseHistogram>* views,
                         std::vector<uint64_t>* extra, int extra_per_view, uint64_t* bytes_sent) {
  int ranks = 1;
  MPI_Comm_size(comm, &ranks);
  const size_t nv = views->size();
  const size_t per = 1 + static_cast<size_t>(extra_per_view);
  // Header: per view its record count and extras; the records follow.
  std::vector<uint64_t> header(nv * per);
  size_t records = 0;
  for (size_t v = 0; v < nv; ++v) {
    header[v * per] = (*views)[v].cells.size();
    records += (*views)[v].cells.size();
    for (int e = 0; e < extra_per_view; ++e) header[v * per + 1 + e] = (*extra)[v * extra_per_view + e];
  }
  std::vector<uint64_t> headers(header.size() * ranks);
  MPI_Allgather(header.data(), static_cast<int>(header.size()), MPI_UINT64_T, headers.data(),
                static_cast<int>(header.size()), MPI_UINT64_T, comm);
  std::vector<char> packed(records * kRecordBytes);
  char* at = packed.data();
  for (const auto& h : *views) {
    for (size_t i = 0; i < h.cells.size(); ++i, at += kRecordBytes) {
      memcpy(at, &h.cells[i], 4);
      memcpy(at + 4, &h.counts[i], 8);
    }
  }
  std::vector<int> lengths(ranks), offsets(ranks);
  size_t all = 0;
  for (int r = 0; r < ranks; ++r) {
    uint64_t n = 0;
    for (size_t v = 0; v < nv; ++v) n += headers[r * header.size() + v * per];
    lengths[r] = static_cast<int>(n * kRecordBytes);
    offsets[r] = static_cast<int>(all);
    all += n * kRecordBytes;
  }
  std::vector<char> gathered(all);
  MPI_Allgatherv(packed.data(), static_cast<int>(packed.size()), MPI_BYTE, gathered.data(),
                 lengths.data(), offsets.data(), MPI_BYTE, comm);
  *bytes_sent = header.size() * 8 + packed.size();

  // Per view: every rank's records, sorted by cell, equal cells summed.
  std::vector<const char*> cursor(ranks);
  for (int r = 0; r < ranks; ++r) cursor[r] = gathered.data() + offsets[r];
  std::vector<std::pair<uint32_t, uint64_t>> merged;
  for (size_t v = 0; v < nv; ++v) {
    merged.clear();
    for (int e = 0; e < extra_per_view; ++e) (*extra)[v * extra_per_view + e] = 0;
    for (int r = 0; r < ranks; ++r) {
      const uint64_t n = headers[r * header.size() + v * per];
      for (int e = 0; e < extra_per_view; ++e) {
        (*extra)[v * extra_per_view + e] += headers[r * header.size() + v * per + 1 + e];
      }
      for (uint64_t i = 0; i < n; ++i, cursor[r] += kRecordBytes) {
        std::pair<uint32_t, uint64_t> rec;
        memcpy(&rec.first, cursor[r], 4);
        memcpy(&rec.second, cursor[r] + 4, 8);
        merged.push_back(rec);
      }
    }
    std::sort(merged.begin(), merged.end());
    SparseHistogram& h = (*views)[v];
    h.cells.clear();
    h.counts.clear();
    for (const auto& [cell, count] : merged) {
      if (!h.cells.empty() && h.cells.back() == cell) {
        h.counts.back() += count;
      } else {
        h.cells.push_back(cell);
        h.counts.push_back(count);
      }
    }
  }
}

}  // namespace vopt::engine::mpi::detail
