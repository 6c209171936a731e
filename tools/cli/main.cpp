// voxcam CLI entry point (placeholder until the CLI shell lands).
#include <cstdio>

int main() {
  std::puts("voxcam " VOXCAM_VERSION);
  return 0;
}
