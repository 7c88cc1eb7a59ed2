// The families of a catalogue: FamilyRecords in its family tables (families, family_points,
// family_links, family_members, family_snapshots; docs/families.md), written by
// `jamfam trace` and read by `jamfam families`. The tables belong to the catalogue's schema
// (version 3; created, checked and migrated by Catalogue::open); the rows are written and read
// here through the catalogue's SQLite access (jamfam/storage/sql.hpp).
#pragma once
#include <set>
#include <string>
#include <vector>

#include "family_record.hpp"
#include "jamfam/storage/catalogue.hpp"

namespace jamfam {

// The one writer of a catalogue's family tables at a time (trace, explore, paths, a trace
// shard's output): an exclusive flock(2) on "<catalogue>.lock" beside it, held while the
// object lives and released by the kernel when the process ends, kill -9 included (so a
// resumed run never waits for a dead one). Two writers would each trace what the other is
// tracing and store every family twice; the second is refused at once with IoError ("in use
// by another writer", exit 4), before it reads or writes anything. Nested holders in one
// process (explore runs a trace pass) share the lock. The lock file is left in place
// (removing it would race with a writer opening it); it holds nothing. Readers and enumerate
// do not take it: SQLite serialises their transactions, and enumerate writes no family.
class FamilyWriterLock {
 public:
  FamilyWriterLock(const Catalogue& cat, const std::string& what);
  ~FamilyWriterLock();
  FamilyWriterLock(const FamilyWriterLock&) = delete;
  FamilyWriterLock& operator=(const FamilyWriterLock&) = delete;

 private:
  std::string key_;
};

// Removes families stored twice (the same key over the same range, to 1e-9: what two writers
// at once left before FamilyWriterLock; `check` reports them): the lowest id is kept, the
// members, mirror and origin references of the others moved to it, their rows deleted, in one
// transaction. Returns how many were removed. trace and explore run it under the lock.
long remove_duplicate_families(Catalogue& cat);

// Families stored per commit when trace and explore store them in groups (SqlBatch): 64
// families of ~1-3 ms each hold the write lock well under a second, and make a commit's cost
// small against the families' inserts; a kill loses at most the group in progress.
constexpr int kFamiliesPerCommit = 64;

// Stores one family with its points, links, snapshots and member packings in one
// transaction (a killed trace keeps every family stored before it); returns its id.
long add_family(Catalogue& cat, const FamilyRecord& f);
// Every family, by id; with_points: also its points, links, snapshots and members.
std::vector<FamilyRecord> read_families(const Catalogue& cat, bool with_points = true);
// Every family as a curve only: its row without the end records, its window keys and
// points (no links, snapshots or members): what membership look-ups (FamilyIndex) and mirror
// pairing need, in a small part of the memory (a trace pass holds every family).
std::vector<FamilyRecord> read_family_curves(const Catalogue& cat);
// The families with these ids, whole (as read_families), by id; ids not stored are left out.
std::vector<FamilyRecord> read_families_by_id(const Catalogue& cat, const std::vector<long>& ids);
// Indexes on family_links and family_snapshots by family, so that read_families_by_id reads a few families of
// a large file without scanning it (trace shard files have them; made if missing).
void add_lookup_indexes(Catalogue& cat);
// Drops from f what read_family_curves does not read (after f is stored).
void trim_to_curve(FamilyRecord& f);
// The packing ids already on a family.
std::vector<long> family_members(const Catalogue& cat);
// Records packings as members of families already stored, (family id, packing id) pairs, in
// one transaction (the attach pass of trace: packings catalogued after their family was traced).
void add_members(Catalogue& cat, const std::vector<std::pair<long, long>>& family_packing);
// Records each (a, b) as mirror partners, both directions, in one transaction.
// At the vertex (family_id, side): the links with these keys do not continue (continues = 0),
// and `added` are the networks that do (found by expanding the vertex directly); one
// transaction.
void set_vertex_links(Catalogue& cat, long family_id, const std::string& side,
                      const std::vector<std::string>& not_continuing,
                      const std::vector<FamilyLinkRow>& added);
void set_mirrors(Catalogue& cat, const std::vector<std::pair<long, long>>& pairs);
// The vertices `jamfam explore` has expanded, as "family:<id>:<low|high>" (a family's end) or
// "packing:<id>" (a catalogued hyperstatic packing): their continuations are stored (as links,
// or traced). A cache that makes a resumed explore skip them: a catalogue without the table
// (made before it existed) reads as none, and they are expanded again.
std::set<std::string> explored_vertices(const Catalogue& cat);
// Adds vertices to that table (created if missing), in one transaction.
void mark_explored(Catalogue& cat, const std::vector<std::string>& vertices);

}  // namespace jamfam
