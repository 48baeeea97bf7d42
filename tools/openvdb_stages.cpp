// OpenVDB's counterparts of Whorl's stages, timed on one .vdb file: the other half of
// `cargo bench --bench openvdb_stages` (docs/openvdb-stages.md), which builds this driver with
//
//   g++ -O2 -std=c++17 tools/openvdb_stages.cpp -o target/openvdb_stages \
//       -lopenvdb -ltbb -lImath-3_1 -lpthread
//
// against Debian's OpenVDB headers (`apt-get install -y libopenvdb-dev libboost-dev`: the
// headers include Boost's, which libopenvdb-dev does not pull in). Usage:
//
//   openvdb_stages FILE.vdb SURFACE_GRID OUT_DIR REPEAT
//
// and it prints one JSON object per line on stdout, one per stage, each the best of REPEAT
// runs (wall seconds, and the process's CPU seconds in that run):
//
// - read: every grid of FILE, delayed loading off (so every leaf is decoded, as Whorl does);
// - write_blosc / write_zip: those grids written to OUT_DIR/openvdb.vdb with
//   blosc + active mask (the default of OpenVDB and of Whorl) and zip + active mask;
// - sdf_to_sdf: tools::sdfToSdf (fast sweeping, one iteration) of SURFACE_GRID;
// - rebuild: tools::levelSetRebuild of SURFACE_GRID at its own half width;
// - mesh: tools::volumeToMesh of SURFACE_GRID at iso 0, adaptivity 0.
//
// OpenVDB runs with TBB's default thread count (every core).

#include <openvdb/openvdb.h>
#include <openvdb/io/File.h>
#include <openvdb/tools/FastSweeping.h>
#include <openvdb/tools/LevelSetRebuild.h>
#include <openvdb/tools/VolumeToMesh.h>

#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <string>
#include <vector>

namespace {

double cpu_seconds() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    auto s = [](const timeval& t) { return double(t.tv_sec) + 1e-6 * double(t.tv_usec); };
    return s(u.ru_utime) + s(u.ru_stime);
}

struct Timing {
    double wall = 1e300;
    double cpu = 0.0;
};

// The best of `repeat` runs of `f` (its CPU time is the one of the fastest run).
Timing best_of(int repeat, const std::function<void()>& f) {
    Timing best;
    for (int i = 0; i < repeat; ++i) {
        double c0 = cpu_seconds();
        auto t0 = std::chrono::steady_clock::now();
        f();
        double wall =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        double cpu = cpu_seconds() - c0;
        if (wall < best.wall) {
            best.wall = wall;
            best.cpu = cpu;
        }
    }
    return best;
}

void report(const char* stage, const Timing& t, const std::string& extra) {
    std::printf("{\"stage\": \"%s\", \"seconds\": %.6f, \"cpu_seconds\": %.6f%s%s}\n", stage,
                t.wall, t.cpu, extra.empty() ? "" : ", ", extra.c_str());
    std::fflush(stdout);
}

openvdb::GridPtrVecPtr read_all(const std::string& path) {
    openvdb::io::File f(path);
    f.open(/*delayLoad=*/false);
    auto grids = f.getGrids();
    f.close();
    return grids;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 5) {
        std::fprintf(stderr, "usage: %s FILE.vdb SURFACE_GRID OUT_DIR REPEAT\n", argv[0]);
        return 2;
    }
    const std::string path = argv[1], surface_name = argv[2], out_dir = argv[3];
    const int repeat = std::max(1, std::atoi(argv[4]));
    openvdb::initialize();
    try {
        openvdb::GridPtrVecPtr grids;
        Timing t = best_of(repeat, [&] { grids = read_all(path); });
        openvdb::Index64 active = 0;
        openvdb::FloatGrid::Ptr surface;
        for (auto& g : *grids) {
            active += g->activeVoxelCount();
            if (g->getName() == surface_name) {
                surface = openvdb::gridPtrCast<openvdb::FloatGrid>(g);
            }
        }
        if (!surface) {
            std::fprintf(stderr, "%s has no float grid named \"%s\"\n", path.c_str(),
                         surface_name.c_str());
            return 1;
        }
        report("read", t,
               "\"grids\": " + std::to_string(grids->size()) +
                   ", \"active_voxels\": " + std::to_string(active));

        const std::string out = out_dir + "/openvdb.vdb";
        const std::pair<const char*, uint32_t> codecs[] = {
            {"write_blosc", openvdb::io::COMPRESS_BLOSC | openvdb::io::COMPRESS_ACTIVE_MASK},
            {"write_zip", openvdb::io::COMPRESS_ZIP | openvdb::io::COMPRESS_ACTIVE_MASK},
        };
        for (const auto& [stage, flags] : codecs) {
            t = best_of(repeat, [&] {
                openvdb::io::File f(out);
                f.setCompression(flags);
                f.write(*grids);
                f.close();
            });
            std::FILE* fp = std::fopen(out.c_str(), "rb");
            long bytes = -1;
            if (fp) {
                std::fseek(fp, 0, SEEK_END);
                bytes = std::ftell(fp);
                std::fclose(fp);
            }
            report(stage, t, "\"bytes\": " + std::to_string(bytes));
        }
        std::remove(out.c_str());

        openvdb::FloatGrid::Ptr swept;
        t = best_of(repeat, [&] { swept = openvdb::tools::sdfToSdf(*surface, 0.0f, 1); });
        report("sdf_to_sdf", t,
               "\"active_voxels\": " + std::to_string(swept ? swept->activeVoxelCount() : 0));
        swept.reset();

        const float half_width = surface->background() / float(surface->voxelSize()[0]);
        openvdb::FloatGrid::Ptr rebuilt;
        t = best_of(repeat, [&] {
            rebuilt = openvdb::tools::levelSetRebuild(*surface, 0.0f, half_width);
        });
        report("rebuild", t,
               "\"active_voxels\": " + std::to_string(rebuilt->activeVoxelCount()));
        rebuilt.reset();

        std::vector<openvdb::Vec3s> points;
        std::vector<openvdb::Vec3I> triangles;
        std::vector<openvdb::Vec4I> quads;
        t = best_of(repeat, [&] {
            points.clear();
            triangles.clear();
            quads.clear();
            openvdb::tools::volumeToMesh(*surface, points, triangles, quads, 0.0, 0.0);
        });
        report("mesh", t,
               "\"vertices\": " + std::to_string(points.size()) +
                   ", \"triangles\": " + std::to_string(triangles.size() + 2 * quads.size()));
    } catch (const std::exception& e) {
        std::fprintf(stderr, "%s: %s\n", path.c_str(), e.what());
        return 1;
    }
    return 0;
}
