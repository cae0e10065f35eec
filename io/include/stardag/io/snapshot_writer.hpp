#pragma once
// Snapshots in the Gadget HDF5 layout (SnapFormat 3), double precision, with /Header, /Units
// and /Parameters. All ranks of `comm` write one file collectively through parallel HDF5:
// each rank contributes its local particles at the offset of the ranks before it.
#include <mpi.h>

#include <map>
#include <string>

#include "stardag/snapshot.hpp"
#include "stardag/units.hpp"

namespace stardag::io {

struct SnapshotOptions {
  Units units;
  bool accelerations = false;                     // write Acceleration, Potential and TimeStep
  bool physics = false;                           // write the cooling / star-formation fields
  std::map<std::string, std::string> parameters;  // resolved config, one attribute per key
};

// Writes through partial_path(path) and renames when complete, reading one column at a time.
// Collective over `comm`.
void write_snapshot(const std::string& path, const SnapshotColumns& columns,
                    const SnapshotOptions& options, MPI_Comm comm = MPI_COMM_WORLD);
inline void write_snapshot(const std::string& path, const Snapshot& snapshot,
                           const SnapshotOptions& options, MPI_Comm comm = MPI_COMM_WORLD) {
  write_snapshot(path, StoredColumns(snapshot), options, comm);
}

}  // namespace stardag::io
