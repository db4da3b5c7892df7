<?xml version="1.0"?>
<!-- Größe: written by an editor in Latin-1 -->
<robot name="r"><link name="a"/></robot>
