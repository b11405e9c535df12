// The labelling page's files (src/label/page/), compiled into the binary by cmake/embed_page.cmake so
// that `grasp label` needs nothing beside it and fetches nothing.
#pragma once
#include <string_view>

namespace grasp::label {

std::string_view page_html();  // page/index.html
std::string_view page_js();    // page/page.js
std::string_view page_css();   // page/page.css

}  // namespace grasp::label
