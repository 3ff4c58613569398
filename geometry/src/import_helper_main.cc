// insp-import: the program the mesh loader (ReadMeshFile) execs to read a point cloud and
// reconstruct its surface in a process of its own, under the loader's time and memory limits.
// A fresh process makes the reconstruction reproducible: CGAL's advancing front orders tied
// candidates by their addresses, which in a forked child depend on what the parent did before.
#include "mesh_io_internal.h"

int main(int argc, char** argv) { return insp::geometry::internal::RunCloudImportHelper(argc, argv); }
