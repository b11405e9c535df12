// "Did you mean": the closest known name to a mistyped one (keys, subcommands, file names).
#pragma once
#include <filesystem>
#include <string>
#include <vector>

namespace grasp {

// Optimal-string-alignment distance (Levenshtein plus swaps of neighbours), case-insensitive.
int edit_distance(const std::string& a, const std::string& b);

// The candidate closest to `word` if it is close enough to be a typo (distance <= 1 for words up
// to 4 characters, <= 2 up to 8, else <= 3; ties: the first candidate), else "".
std::string closest_name(const std::string& word, const std::vector<std::string>& candidates);

// " (did you mean 'x'?)" for closest_name, or "".
std::string did_you_mean(const std::string& word, const std::vector<std::string>& candidates);

// For a path that does not exist: " (did you mean 'DIR/x'?)" naming the closest entry of its
// folder (or of the nearest folder that exists, for a mistyped folder), or "".
std::string did_you_mean_path(const std::filesystem::path& missing);

}  // namespace grasp
