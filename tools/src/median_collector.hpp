// A Google Benchmark reporter that keeps the median wall time per benchmark, for the `sar bench`
// commands that print their own tables and JSON.
#pragma once

#include <benchmark/benchmark.h>

#include <map>
#include <string>

namespace sar::tools {

class MedianCollector : public benchmark::BenchmarkReporter {
 public:
  bool ReportContext(const Context&) override { return true; }
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs)
      if (r.run_type == Run::RT_Aggregate && r.aggregate_name == "median")
        seconds[r.run_name.function_name] = r.real_accumulated_time / static_cast<double>(r.iterations);
  }
  std::map<std::string, double> seconds;  ///< median seconds per iteration
};

}  // namespace sar::tools
