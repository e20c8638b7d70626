// A writer process for the site-database process tests: it writes maps whose
// content follows from a seed (store_test_util.h) so that the test, in
// another process, can kill it with SIGKILL and check what survived.
//
//   store_writer_helper pause DB MARKER NX NY LAYERS SEED
//       writes one map and, halfway through its layers (inside the open
//       write transaction), creates the file MARKER and sleeps until killed;
//   store_writer_helper loop DB NX NY LAYERS FIRST_SEED
//       writes maps labelled "seed N" for N = FIRST_SEED, FIRST_SEED+1, ...
//       until killed, printing each committed version on stdout.
// Exit code 1 and a line on stderr on any error.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "store/store_test_util.h"

namespace {

int Usage() {
  std::fprintf(stderr,
               "usage: store_writer_helper pause DB MARKER NX NY LAYERS SEED\n"
               "       store_writer_helper loop DB NX NY LAYERS FIRST_SEED\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  using magmap::test::SeedMap;
  using magmap::test::TestGrid;
  try {
    if (argc < 2) return Usage();
    const std::string mode = argv[1];
    if (mode == "pause" && argc == 8) {
      magmap::store::SiteDatabase db = magmap::store::SiteDatabase::Open(argv[2]);
      const std::string marker = argv[3];
      magmap::store::MapWrite w;
      w.map = SeedMap(std::atoi(argv[7]), TestGrid(std::atoi(argv[4]), std::atoi(argv[5])),
                      std::atoi(argv[6]));
      w.label = std::string("seed ") + argv[7];
      db.WriteMap(w, [&](std::int64_t done, std::int64_t total) {
        if (done * 2 < total) return;
        if (FILE* f = std::fopen(marker.c_str(), "w")) std::fclose(f);
        for (;;) ::pause();  // until SIGKILL
      });
      std::fprintf(stderr, "store_writer_helper: the write finished without a pause\n");
      return 1;
    }
    if (mode == "loop" && argc == 7) {
      magmap::store::SiteDatabase db = magmap::store::SiteDatabase::Open(argv[2]);
      const magmap::GridSpec grid = TestGrid(std::atoi(argv[3]), std::atoi(argv[4]));
      const int layers = std::atoi(argv[5]);
      for (int seed = std::atoi(argv[6]);; ++seed) {
        magmap::store::MapWrite w;
        w.map = SeedMap(seed, grid, layers);
        w.label = "seed " + std::to_string(seed);
        const std::int64_t v = db.WriteMap(w);
        std::printf("%lld\n", static_cast<long long>(v));
        std::fflush(stdout);
      }
    }
    return Usage();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "store_writer_helper: %s\n", e.what());
    return 1;
  }
}
