// A point on a curve of degenerate square networks, met by the N = 8, gamma = 0 walk before
// walk_vertex tested singular values: its 15 contacts touch, J is square, KLU's rcond passes
// it, and J's smallest / largest singular value is ~1e-17 (dumped with %a: exact).
constexpr double kDegenerateGamma = 0x0p+0, kDegenerateA = 0x1.2d3011ea5f84cp-2;
constexpr int kDegenerateN = 8;
constexpr double kDegenerateX[][2] = {{0x1.0ab045604fcddp-1, 0x1.e54780760525bp-1}, {-0x1.3d97ce2a4ec64p-3, 0x1.c8771452308b3p-2}, {0x1.afa362243431fp-1, 0x1.26d2259bd9e0dp+0}, {0x1.09b99b0f17b15p-1, 0x1.4eb04184a0a1cp-1}, {0x1.ae7b61f477926p-1, 0x1.98eecc7d6c59p-1}, {0x1.7b766e1c12eafp-3, 0x1.0ba53535b119cp-4}, {0x1.7cadceb531046p-3, 0x1.12f4c272851cap-1}, {0x1.0bd845900c6d5p-1, 0x1.33f9fe60991ccp-2}};
constexpr int kDegenerateRattler[] = {0, 0, 0, 0, 0, 0, 0, 0};
constexpr int kDegenerateContacts[][4] = {{0, 7, 0, 1}, {1, 2, -1, -1}, {1, 6, 0, 0}, {2, 4, 0, 0}, {2, 7, 0, 1}, {3, 4, 0, 0}, {3, 6, 0, 0}, {3, 7, 0, 0}, {5, 7, 0, 0}, {6, 7, 0, 0}, {2, 5, 1, 1}, {1, 4, -1, 0}, {0, 3, 0, 0}, {1, 7, -1, 0}, {0, 4, 0, 0}};
