// Solver host processes (SPEC §5.3: MUMPS in Ipopt 3.11.9 is not thread-safe, so one
// process solves one problem at a time). A server starts K hosts — copies of its own
// executable run with `--solver-host FD` — and from then on every MpcController of the
// process keeps its Ipopt problem (and warm start) in one of them: K solves run at once,
// one per core. A host that dies (a crash in MUMPS) is started again; its controllers are
// rebuilt there on their next solve, which returns the controller's fallback command.
#pragma once

#include <vector>

namespace insp::mpc {

/// When argv is `PROGRAM --solver-host FD`, serves solves on FD until it is closed, then
/// returns true (main returns). Else false. First thing in main of a program that calls
/// StartSolverHosts.
bool RunSolverHostIfAsked(int argc, char** argv);

/// Starts `hosts` solver host processes of this executable (/proc/self/exe); 0 stops using
/// them. Controllers created afterwards solve there. Throws std::runtime_error when a host
/// cannot be started.
void StartSolverHosts(int hosts);
/// Stops the hosts (closes their pipes; they exit). Controllers must be gone by then.
void StopSolverHosts();
int SolverHosts();  // how many run (0: solves stay in this process)
/// Their process ids (for memory accounting, and tests).
std::vector<int> SolverHostPids();

}  // namespace insp::mpc
