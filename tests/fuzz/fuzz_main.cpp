// The seeded mutator that drives fuzz_inputs.cpp without libFuzzer: runs every corpus file,
// then `runs` mutants of them (bit flips, byte edits, splices, inserted tokens that broke
// parsers before: huge digits, 1e400, -0, nan, duplicate keys, deep nesting), from a fixed seed
// so that a failure is reproducible. A crash or abort is the failure; the input that caused it
// is written to fuzz-crash.bin first.
//   fuzz_inputs CORPUS_DIR [runs=20000] [seed=1]
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace {
const std::vector<std::string> kTokens = {"1e400",
                                          "-1e400",
                                          "-0",
                                          "nan",
                                          "inf",
                                          "1e-400",
                                          "9223372036854775807",
                                          "18446744073709551616",
                                          "\"N\":6,\"N\":8,",
                                          "[[[[[[[[",
                                          "{\"a\":",
                                          ":",
                                          ",",
                                          "0:1:0",
                                          "0:1e5:1e-5",
                                          "\"dim\":3",
                                          "\"dim\":2",
                                          "\"positions\":[[",
                                          "]]",
                                          "\"contacts\":[{\"i\":0,\"j\":1,\"image\":[0,0]}]",
                                          "\xff\xfe",
                                          std::string(1, '\0'),
                                          std::string(300, '9')};

std::string mutate(std::string s, const std::vector<std::string>& corpus, std::mt19937_64& rng) {
  auto pick = [&](std::size_t n) {
    return n == 0 ? std::size_t{0} : std::uniform_int_distribution<std::size_t>(0, n - 1)(rng);
  };
  const int edits = 1 + static_cast<int>(pick(4));
  for (int e = 0; e < edits; ++e) {
    switch (pick(6)) {
      case 0:  // flip a bit
        if (s.size() > 1) s[1 + pick(s.size() - 1)] ^= static_cast<char>(1u << pick(8));
        break;
      case 1:  // overwrite a byte
        if (s.size() > 1) s[1 + pick(s.size() - 1)] = static_cast<char>(pick(256));
        break;
      case 2:  // delete a span
        if (s.size() > 2) {
          const std::size_t at = 1 + pick(s.size() - 1);
          s.erase(at, 1 + pick(std::min<std::size_t>(16, s.size() - at)));
        }
        break;
      case 3:  // insert a token
        s.insert(1 + pick(s.size()), kTokens[pick(kTokens.size())]);
        break;
      case 4: {  // splice with another corpus entry
        const std::string& o = corpus[pick(corpus.size())];
        if (o.size() > 1 && s.size() > 1)
          s = s.substr(0, 1 + pick(s.size() - 1)) + o.substr(1 + pick(o.size() - 1));
        break;
      }
      default:  // retarget (selector byte)
        s[0] = static_cast<char>(pick(4));
        break;
    }
  }
  if (s.empty()) s.push_back('\0');
  return s;
}

void one(const std::string& s) {
  {
    std::ofstream("fuzz-crash.bin", std::ios::binary) << s;  // left behind only if the run dies
  }
  LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(s.data()), s.size());
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: fuzz_inputs CORPUS_DIR [runs] [seed]\n");
    return 2;
  }
  const long runs = argc > 2 ? std::stol(argv[2]) : 20000;
  const std::uint64_t seed = argc > 3 ? std::stoull(argv[3]) : 1;
  std::vector<std::string> corpus;
  for (const auto& f : std::filesystem::directory_iterator(argv[1])) {
    std::ifstream in(f.path(), std::ios::binary);
    corpus.emplace_back(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  if (corpus.empty()) {
    std::fprintf(stderr, "fuzz_inputs: no corpus files in '%s'\n", argv[1]);
    return 2;
  }
  for (const auto& s : corpus) one(s);
  std::mt19937_64 rng(seed);
  for (long k = 0; k < runs; ++k) one(mutate(corpus[k % corpus.size()], corpus, rng));
  std::filesystem::remove("fuzz-crash.bin");
  std::printf("fuzz_inputs: %zu corpus inputs and %ld mutants, seed %llu: no finding\n", corpus.size(), runs,
              static_cast<unsigned long long>(seed));
  return 0;
}
