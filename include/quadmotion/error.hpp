// Typed exceptions for quadmotion. Every message starts with "quadmotion: " and names
// the file (when there is one), the place (byte offset, line, frame, marker) and what
// was expected versus what was found, so that the CLI can print it as one line.
#pragma once

#include <stdexcept>
#include <string>

namespace quadmotion {

// Base class of every error the library throws on purpose.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message);
};

// Input file is malformed: `file`, `place` (e.g. "byte 512", "line 7", "frame 3")
// and `what` (expected versus found) are joined into one line.
class FormatError : public Error {
 public:
  FormatError(const std::string& file, const std::string& place, const std::string& what);
  const std::string& file() const { return file_; }

 private:
  std::string file_;
};

// A caller passed an invalid option or argument (unknown trial, k = 0, ...).
class InvalidArgument : public Error {
 public:
  explicit InvalidArgument(const std::string& what);
};

// A database operation failed (SQLite error, schema mismatch, missing trial).
class DatabaseError : public Error {
 public:
  explicit DatabaseError(const std::string& what);
};

}  // namespace quadmotion
