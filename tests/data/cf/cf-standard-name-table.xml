<?xml version="1.0"?>
<standard_name_table>
   <version_number>0</version_number>
   <last_modified>2026-12-19T00:00:00Z</last_modified>
   <institution>lmcb tests: an offline stand-in, no entries (README.md)</institution>
   <contact>lmcb</contact>
</standard_name_table>
