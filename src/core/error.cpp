#include "saddle/error.hpp"

#include <utility>

namespace saddle {
namespace {
std::string compose(const std::string& context, const std::string& problem, const std::string& hint) {
  std::string s = context.empty() ? problem : context + ": " + problem;
  if (!hint.empty()) s += " (hint: " + hint + ")";
  return s;
}
}  // namespace

Error::Error(ErrorCode code, std::string context, std::string problem, std::string hint)
    : std::runtime_error(compose(context, problem, hint)),
      code_(code),
      context_(std::move(context)),
      problem_(std::move(problem)),
      hint_(std::move(hint)) {}

}  // namespace saddle
