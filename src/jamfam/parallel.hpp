// Ordered parallel map over an index range (the one thread pool of jamfam).
#pragma once
#include <functional>
#include <string>

namespace jamfam {

// Run work(k) for k in [0, count) on `threads` threads; emit(k, result) is called on the
// calling thread in order of k (so output does not depend on the thread count) as soon as
// results are ready. Work is handed out in chunks so memory stays bounded whatever the
// count. An exception from work stops the run and is rethrown after the threads join;
// failing to start a thread throws IoError.
void run_ordered(long count, int threads, const std::function<std::string(long)>& work,
                 const std::function<void(long, const std::string&)>& emit);

}  // namespace jamfam
