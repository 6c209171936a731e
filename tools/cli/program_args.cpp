// The options of simulate and verify that describe what the program runs on (issue 21): tool
// table, machine profile, subroutine folders (cli.h ProgramArgs).
#include "gcode/machine_profile.h"
#include "simulator/job_common.h"
#include "tools/cli/cli.h"

namespace voxcam::cli {

void addProgramOptions(CLI::App* cmd, ProgramArgs& a) {
  cmd->add_option("--tool-table", a.toolTable,
                  "LinuxCNC tool table (T P D Z): G43 H length offsets (a holder's stick-out) "
                  "and G41/G42 D diameters");
  cmd->add_option("--machine", a.machine,
                  "MACHINE.json: rapid rates, acceleration, tool-change time, travel limits "
                  "(README: machine profile)");
  cmd->add_option("--subroutine-path", a.subroutinePath,
                  "Folder searched for name.ngc of an o<name> call the program does not define, "
                  "after the program's own folder (LinuxCNC's SUBROUTINE_PATH); repeatable");
}

simulator::ProgramSetup programSetup(const ProgramArgs& a) {
  simulator::ProgramSetup p;
  p.subroutinePath = a.subroutinePath;
  p.toolTable = a.toolTable;
  if (!a.machine.empty()) p.machine = gcode::readMachineProfile(a.machine);
  return p;
}

}  // namespace voxcam::cli
