#include "cli.hpp"

int main(int argc, char** argv) { return evowalk::run_cli(argc, argv); }
