#include "deepig/common/choice.h"

#include <stdexcept>

namespace deepig {

std::string JoinChoices(const std::vector<std::string>& choices) {
  std::string all;
  for (const std::string& c : choices) all += (all.empty() ? "" : ", ") + c;
  return all;
}

size_t ChoiceIndex(const std::string& option, const std::string& value,
                   const std::vector<std::string>& choices) {
  for (size_t i = 0; i < choices.size(); ++i) {
    if (choices[i] == value) return i;
  }
  throw std::invalid_argument(option + " must be one of " + JoinChoices(choices) + "; got '" +
                              value + "'");
}

}  // namespace deepig
