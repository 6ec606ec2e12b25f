// What kind of input a command was given: commands that take "a motion file or a database"
// (check, gait) tell them apart by the SQLite file header, not by the extension.
#pragma once

#include <fstream>
#include <string>

namespace quadmotion::cli {

// True when `path` starts with SQLite's 16-byte magic string (a quadmotion database).
inline bool is_sqlite_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char head[16] = {};
  in.read(head, sizeof head);
  return in.gcount() == 16 && std::string(head, 16) == std::string("SQLite format 3\0", 16);
}

}  // namespace quadmotion::cli
