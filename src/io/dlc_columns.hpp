// DeepLabCut columns to a Track2D, shared by the CSV and the HDF5 readers so that the two
// give the same track for the same predictions.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "quadmotion/io.hpp"

namespace quadmotion::io::detail {

// A DeepLabCut DataFrame as read from a file: column labels (scorer, [individual,] bodypart,
// coord), values row-major (rows x columns, NaN = empty), one name per row (the frame
// number or the image path) and, when the file names them, the column level names.
struct DlcTable {
  int64_t rows = 0;
  std::vector<std::vector<std::string>> columns;
  std::vector<double> values;
  std::vector<std::string> frame_names;
  std::vector<std::string> level_names;
};

// Which level of a column label is the individual, the body part and the coordinate
// (individual -1 for single-animal files); throws FormatError when the labels do not fit.
struct DlcLevels {
  int individual = -1, bodypart = 1, coord = 2;
};
DlcLevels dlc_levels(const std::string& file, const std::string& where, const DlcTable& t);

// The individuals of a multi-animal file in order of first appearance (empty for one animal).
std::vector<std::string> dlc_individuals(const DlcTable& t, const DlcLevels& levels);

// Points named <bodypart> (one animal, or the one chosen by options.individual) or
// <individual>_<bodypart>; x, y and an optional likelihood per point; likelihood below
// options.likelihood_threshold makes a point missing.
Track2D dlc_columns_to_track(const std::string& file, const std::string& where, const DlcTable& t,
                             const Read2DOptions& options, Warnings* warnings);

// The error for an --individual the file does not hold.
[[noreturn]] void unknown_individual(const std::string& file, const std::string& name,
                                     const std::vector<std::string>& individuals);

}  // namespace quadmotion::io::detail
