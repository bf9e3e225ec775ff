#pragma once
// The one error type core throws (STYLE.md item 9). Its message is a single line a user can act
// on: it names the file or input and says what is wrong and, where there is one, what to do.
// Programs catch it at the edge, print the message and exit with code 2.

#include <stdexcept>
#include <string>

namespace panoman {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace panoman
