#include "common/core/flags.h"

#include <cstdlib>
#include <sstream>

namespace dslam::common {

FlagParser::FlagParser(std::string program, std::string summary)
    : program_(std::move(program)), summary_(std::move(summary)) {}

void FlagParser::Add(const std::string& name, std::string* value, const std::string& help) {
  flags_.push_back({name, help, value->empty() ? "" : *value, false,
                    [value](const std::string& s) {
                      *value = s;
                      return true;
                    }});
}

void FlagParser::Add(const std::string& name, int* value, const std::string& help) {
  flags_.push_back({name, help, std::to_string(*value), false, [value](const std::string& s) {
                      char* end = nullptr;
                      const long v = std::strtol(s.c_str(), &end, 10);
                      if (s.empty() || *end != '\0') return false;
                      *value = static_cast<int>(v);
                      return true;
                    }});
}

void FlagParser::Add(const std::string& name, double* value, const std::string& help) {
  std::ostringstream d;
  d << *value;
  flags_.push_back({name, help, d.str(), false, [value](const std::string& s) {
                      char* end = nullptr;
                      const double v = std::strtod(s.c_str(), &end);
                      if (s.empty() || *end != '\0') return false;
                      *value = v;
                      return true;
                    }});
}

void FlagParser::AddSwitch(const std::string& name, bool* value, const std::string& help) {
  flags_.push_back({name, help, "", true, [value](const std::string&) {
                      *value = true;
                      return true;
                    }});
}

void FlagParser::AddRepeated(const std::string& name, std::vector<std::string>* values,
                             const std::string& help) {
  flags_.push_back({name, help + " (repeatable)", "", false, [values](const std::string& s) {
                      values->push_back(s);
                      return true;
                    }});
}

FlagParser::Flag* FlagParser::Find(const std::string& name) {
  for (auto& f : flags_)
    if (f.name == name) return &f;
  return nullptr;
}

bool FlagParser::WasSet(const std::string& name) const {
  for (const auto& f : flags_)
    if (f.name == name) return f.seen;
  return false;
}

Status FlagParser::Parse(int argc, char** argv, int first) {
  std::vector<std::string> args;
  for (int i = first; i < argc; ++i) args.emplace_back(argv[i]);
  return Parse(args);
}

Status FlagParser::Parse(const std::vector<std::string>& args) {
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg == "--help" || arg == "-h") {
      help_requested_ = true;
      continue;
    }
    if (arg.rfind("--", 0) != 0) {
      positional_.push_back(arg);
      continue;
    }
    std::string name = arg.substr(2);
    std::string value;
    bool has_value = false;
    if (const auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
      has_value = true;
    }
    Flag* flag = Find(name);
    if (flag == nullptr) return Status::Error("unknown flag --" + name + " (see --help)");
    if (flag->is_switch) {
      if (has_value) return Status::Error("--" + name + " takes no value");
      flag->set("");
      flag->seen = true;
      continue;
    }
    if (!has_value) {
      if (i + 1 >= args.size()) return Status::Error("--" + name + " needs a value");
      value = args[++i];
    }
    if (!flag->set(value)) return Status::Error("bad value '" + value + "' for --" + name);
    flag->seen = true;
  }
  return Status::Ok();
}

std::string FlagParser::Help() const {
  std::ostringstream out;
  out << "Usage: " << program_ << " [flags]\n" << summary_ << "\n\nFlags:\n";
  for (const auto& f : flags_) {
    std::string head = "  --" + f.name + (f.is_switch ? "" : " VALUE");
    out << head;
    if (head.size() < 28) out << std::string(28 - head.size(), ' ');
    else out << "\n" << std::string(28, ' ');
    out << f.help;
    if (!f.default_text.empty()) out << " (default: " << f.default_text << ")";
    out << "\n";
  }
  out << "  --help                    show this text\n";
  return out.str();
}

}  // namespace dslam::common
