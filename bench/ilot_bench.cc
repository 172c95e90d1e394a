// ilot-bench: `ilot-bench NAME [--quick] [flags]` runs one registered benchmark and prints JSON
// lines on stdout; `ilot-bench` alone lists them.
#include "ilot/util/cli.h"

int main(int argc, char** argv) { return ilot::cli::Dispatch("ilot-bench", argc, argv); }
