#include "jamfam/network/network_key.hpp"

#include <nauty.h>

#include <algorithm>
#include <cstdint>
#include <map>
#include <set>
#include <sstream>

#include "jamfam/base/errors.hpp"

namespace jamfam {

namespace {
thread_local std::vector<std::vector<int>>* g_generators = nullptr;
void collect_automorphism(int /*count*/, int* perm, int* /*orbits*/, int /*numorbits*/, int /*stabvertex*/,
                          int n) {
  if (g_generators) g_generators->emplace_back(perm, perm + n);
}
constexpr std::size_t kMaxGroup = 20000;
}  // namespace

std::string key_digest(const std::string& key) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : key) h = (h ^ c) * 1099511628211ull;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

template <int D>
std::string network_key(const ContactNetwork<D>& net, const std::vector<double>& shat, double gamma) {
  // Express images in the basis of gamma reduced to [0, 1): a2(gamma) = a2(gamma_r) + k a1, so
  // n1 a1 + n2 a2(gamma) = (n1 + k n2) a1 + n2 a2(gamma_r). The key is then periodic in gamma.
  const double kf = std::floor(gamma);
  if (!(std::abs(kf) < 1e9)) throw InvalidArgument("network_key: gamma out of range");
  const int k_shift = static_cast<int>(kf);
  // Rattlers carry no contacts: they enter only as counts per size (as isolated vertices they
  // would multiply the automorphism group by the factorial of their number).
  std::vector<int> bb;  // backbone particles
  std::vector<int> vid(net.N, -1);
  for (int v = 0; v < net.N; ++v)
    if (!net.rattler[v]) vid[v] = static_cast<int>(bb.size()), bb.push_back(v);
  const int np = static_cast<int>(bb.size());
  const int nc = static_cast<int>(net.contacts.size());
  const int n = np + nc;
  std::vector<double> sizes(shat.begin(), shat.end());
  std::sort(sizes.begin(), sizes.end());
  sizes.erase(std::unique(sizes.begin(), sizes.end()), sizes.end());
  auto size_rank = [&](int particle) {
    return static_cast<int>(std::lower_bound(sizes.begin(), sizes.end(), shat[particle]) - sizes.begin());
  };
  struct C {
    int i, j;  // vertex ids
    IVec<D> n;
  };
  std::vector<C> cts;
  for (const auto& c : net.contacts) {
    if (vid[c.i] < 0 || vid[c.j] < 0) throw InvalidArgument("network_key: a contact involves a rattler");
    C e{vid[c.i], vid[c.j], c.n};
    e.n[0] += k_shift * c.n[1];
    cts.push_back(e);
  }
  // Colour classes: backbone particles by size, then contacts.
  auto colour = [&](int v) -> int { return v >= np ? static_cast<int>(sizes.size()) : size_rank(bb[v]); };
  std::vector<int> order(n);
  for (int v = 0; v < n; ++v) order[v] = v;
  std::stable_sort(order.begin(), order.end(), [&](int u, int v) { return colour(u) < colour(v); });
  std::vector<int> lab(order), ptn(n), orbits(n);
  for (int k = 0; k < n; ++k) ptn[k] = (k + 1 < n && colour(order[k + 1]) == colour(order[k])) ? 1 : 0;

  const int m = SETWORDSNEEDED(n);
  nauty_check(WORDSIZE, m, n, NAUTYVERSIONID);
  std::vector<graph> g(static_cast<std::size_t>(m) * n, 0), cg(static_cast<std::size_t>(m) * n, 0);
  for (int c = 0; c < nc; ++c) {
    ADDONEEDGE(g.data(), np + c, cts[c].i, m);
    ADDONEEDGE(g.data(), np + c, cts[c].j, m);
  }
  DEFAULTOPTIONS_GRAPH(options);
  statsblk stats;
  options.getcanon = TRUE;
  options.defaultptn = FALSE;
  options.userautomproc = collect_automorphism;
  std::vector<std::vector<int>> gens;
  g_generators = &gens;
  // nauty keeps a per-thread workspace (TLS) it never frees; each worker thread that ends
  // would leak it (LeakSanitizer: ~10 KB per thread per run, forever in a long-lived Python
  // process). Released when the thread exits.
  struct NautyWorkspace {
    ~NautyWorkspace() {
      nauty_freedyn();
      nautil_freedyn();
      naugraph_freedyn();
    }
  };
  thread_local NautyWorkspace release_at_thread_exit;
  (void)release_at_thread_exit;
  densenauty(g.data(), lab.data(), ptn.data(), orbits.data(), &options, &stats, m, n, cg.data());
  g_generators = nullptr;

  std::vector<int> pos(n);  // canonical label of each vertex
  for (int k = 0; k < n; ++k) pos[lab[k]] = k;

  // The automorphism group, by closure over the generators.
  std::vector<int> id(n);
  for (int v = 0; v < n; ++v) id[v] = v;
  std::set<std::vector<int>> group{id};
  std::vector<std::vector<int>> frontier{id};
  while (!frontier.empty()) {
    std::vector<std::vector<int>> next;
    for (const auto& e : frontier)
      for (const auto& gen : gens) {
        std::vector<int> p(n);
        for (int v = 0; v < n; ++v) p[v] = gen[e[v]];
        if (group.insert(p).second) {
          if (group.size() > kMaxGroup)
            throw NumericError(
                "network_key: automorphism group of the contact network larger than 20000 elements (a "
                "crystal?)");
          next.push_back(std::move(p));
        }
      }
    frontier.swap(next);
  }

  // Under labelling lambda(v) = pos[g[v]], gauge-fix and list voltages in edge-label order.
  std::vector<int> best;
  std::vector<std::pair<int, int>> ends;  // (lo, hi) particle labels per edge label
  // Cell symmetries that hold at every gamma: the inversion r -> -r (sign), and in 3D also
  // the mirror z -> -z (zsign; a3 = (0, 0, L) is orthogonal to the shear plane).
  const std::vector<int> zsigns = D == 3 ? std::vector<int>{+1, -1} : std::vector<int>{+1};
  for (int sign : {+1, -1})
    for (int zsign : zsigns)
      for (const auto& aut : group) {
        std::vector<int> lam(n);
        for (int v = 0; v < n; ++v) lam[v] = pos[aut[v]];
        // Edges by label: oriented lo -> hi.
        struct E {
          int lo, hi;
          IVec<D> volt;
        };
        std::vector<E> edges(nc);
        for (int c = 0; c < nc; ++c) {
          const auto& ct = cts[c];
          E e{lam[ct.i], lam[ct.j], ct.n};
          for (auto& q : e.volt) q *= sign;  // sign -1: the inverted packing r -> -r
          e.volt[D - 1] *= zsign;            // zsign -1 (3D): the mirrored packing z -> -z
          if (e.lo > e.hi) {
            std::swap(e.lo, e.hi);
            for (auto& q : e.volt) q = -q;
          }
          edges[lam[np + c] - np] = e;
        }
        // BFS forest over particle labels, incident edges visited in edge-label order.
        std::vector<std::vector<int>> inc(np);
        for (int k = 0; k < nc; ++k) inc[edges[k].lo].push_back(k), inc[edges[k].hi].push_back(k);
        std::vector<IVec<D>> pot(np);
        std::vector<char> seen(np, 0);
        for (int root = 0; root < np; ++root) {
          if (seen[root]) continue;
          seen[root] = 1;
          pot[root] = IVec<D>{};
          std::vector<int> queue{root};
          for (std::size_t q = 0; q < queue.size(); ++q) {
            const int u = queue[q];
            for (int k : inc[u]) {
              const E& e = edges[k];
              const int w = e.lo == u ? e.hi : e.lo;
              if (seen[w]) continue;
              seen[w] = 1;
              // Voltage u -> w must vanish after the shift: n' = n + m_u - m_w = 0.
              for (int d = 0; d < D; ++d) pot[w][d] = pot[u][d] + (e.lo == u ? e.volt[d] : -e.volt[d]);
              queue.push_back(w);
            }
          }
        }
        std::vector<int> code;
        code.reserve(static_cast<std::size_t>(nc) * D);
        for (const auto& e : edges)
          for (int d = 0; d < D; ++d) code.push_back(e.volt[d] + pot[e.lo][d] - pot[e.hi][d]);
        if (best.empty() || code < best) {
          best = std::move(code);
          ends.clear();
          for (const auto& e : edges) ends.emplace_back(e.lo, e.hi);
        }
      }
  // Species of each canonical particle label.
  std::ostringstream os;
  std::vector<int> rattlers_by_size(sizes.size(), 0);
  for (int v = 0; v < net.N; ++v)
    if (net.rattler[v]) ++rattlers_by_size[size_rank(v)];
  // k2: 2D keys (and 3D keys before the z mirror was identified); k3: 3D keys with it.
  os << (D == 3 ? "k3;d" : "k2;d") << D << ";n" << net.N << ";r";
  for (std::size_t s = 0; s < sizes.size(); ++s) os << (s ? "." : "") << rattlers_by_size[s];
  os << ";c";
  for (int k = 0; k < np; ++k) os << colour(lab[k]);
  os << ";e";
  for (int k = 0; k < nc; ++k) {
    os << (k ? "," : "") << ends[k].first << '-' << ends[k].second << ':';
    for (int d = 0; d < D; ++d) os << (d ? "." : "") << best[static_cast<std::size_t>(k) * D + d];
  }
  return os.str();
}

template std::string network_key(const ContactNetwork<2>&, const std::vector<double>&, double);
template std::string network_key(const ContactNetwork<3>&, const std::vector<double>&, double);

}  // namespace jamfam
