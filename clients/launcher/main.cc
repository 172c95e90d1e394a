// ilot: the whole cell from one command (`ilot up`; `ilot --help` lists the commands).
#include "ilot/util/cli.h"

int main(int argc, char** argv) { return ilot::cli::Dispatch("ilot", argc, argv); }
