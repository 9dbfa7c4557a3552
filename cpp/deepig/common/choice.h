// A string option that takes one of a fixed list of names (a shield rule, a teacher, a
// learning-rate schedule, ...): one check and one error message for all of them, so that
// every such option names itself and its valid choices the same way when refused.
#ifndef DEEPIG_COMMON_CHOICE_H_
#define DEEPIG_COMMON_CHOICE_H_

#include <cstddef>
#include <string>
#include <vector>

namespace deepig {

// The index of `value` in `choices` (matched exactly, case included). Otherwise throws
// std::invalid_argument "<option> must be one of <a>, <b>, ...; got '<value>'".
size_t ChoiceIndex(const std::string& option, const std::string& value,
                   const std::vector<std::string>& choices);

// "a, b, c": the choices as the error message lists them.
std::string JoinChoices(const std::vector<std::string>& choices);

}  // namespace deepig

#endif  // DEEPIG_COMMON_CHOICE_H_
