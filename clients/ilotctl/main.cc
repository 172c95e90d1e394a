// ilotctl: operations CLI for ilot (`ilotctl --help` lists the commands).
#include "ilot/util/cli.h"

int main(int argc, char** argv) { return ilot::cli::Dispatch("ilotctl", argc, argv); }
