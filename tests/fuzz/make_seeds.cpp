// fuzz_make_seeds DIR: writes generated_seeds(target) of every fuzz target (tests/fuzz/targets.h)
// to DIR/<target>/generated_<i>, for the formats that have no checked-in example.
#include <filesystem>
#include <fstream>
#include <iostream>

#include "tests/fuzz/targets.h"

namespace fs = std::filesystem;

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: fuzz_make_seeds DIR\n";
    return 2;
  }
  try {
    for (const backhoe::fuzz::Target& target : backhoe::fuzz::all_targets()) {
      const fs::path dir = fs::path(argv[1]) / target.name;
      fs::create_directories(dir);
      int i = 0;
      for (const std::string& seed : backhoe::fuzz::generated_seeds(target.name)) {
        const fs::path file = dir / ("generated_" + std::to_string(i++));
        std::ofstream out(file, std::ios::binary);
        out.write(seed.data(), static_cast<std::streamsize>(seed.size()));
        if (!out) throw std::runtime_error("cannot write " + file.string());
      }
    }
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
