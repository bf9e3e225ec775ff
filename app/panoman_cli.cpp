// panoman — the command-line tool. Subcommands are added as core grows.
#include <cstdio>
int main() { std::puts("panoman"); return 0; }
