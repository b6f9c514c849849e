// A small command-line parser shared by every executable: --name VALUE or --name=VALUE,
// boolean switches, --help text built from the declarations, clear errors.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "common/core/status.h"

namespace dslam::common {

class FlagParser {
 public:
  FlagParser(std::string program, std::string summary);

  void Add(const std::string& name, std::string* value, const std::string& help);
  void Add(const std::string& name, int* value, const std::string& help);
  void Add(const std::string& name, double* value, const std::string& help);
  void AddSwitch(const std::string& name, bool* value, const std::string& help);
  // A flag that may be repeated: every occurrence appends its value.
  void AddRepeated(const std::string& name, std::vector<std::string>* values, const std::string& help);

  // Parses argv[first..]. Returns an error for unknown flags, missing or malformed values.
  // Sets help_requested() on --help / -h. Arguments without "--" go to positional().
  Status Parse(int argc, char** argv, int first = 1);
  Status Parse(const std::vector<std::string>& args);

  bool help_requested() const { return help_requested_; }
  const std::vector<std::string>& positional() const { return positional_; }
  // True when the flag appeared on the command line.
  bool WasSet(const std::string& name) const;
  std::string Help() const;

 private:
  struct Flag {
    std::string name;
    std::string help;
    std::string default_text;
    bool is_switch = false;
    std::function<bool(const std::string&)> set;
    bool seen = false;
  };
  Flag* Find(const std::string& name);

  std::string program_;
  std::string summary_;
  std::vector<Flag> flags_;
  std::vector<std::string> positional_;
  bool help_requested_ = false;
};

}  // namespace dslam::common
