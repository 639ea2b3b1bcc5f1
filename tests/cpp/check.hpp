// A minimal check macro for the C++ integration tests: counts failures, prints each with its line.
#pragma once

#include <cstdio>

namespace rmplan_test
{
    inline int &failures()
    {
        static int count = 0;
        return count;
    }
}  // namespace rmplan_test

#define CHECK(condition)                                                                 \
    do                                                                                   \
    {                                                                                    \
        if (!(condition))                                                                \
        {                                                                                \
            std::fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #condition); \
            ++rmplan_test::failures();                                                   \
        }                                                                                \
    } while (0)
